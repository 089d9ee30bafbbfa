// _textformat.cpp - the formatting loop of the text .nl writer.
//
// The writer describes a run of records (lines, or groups of lines) as fields side by side over the
// same records: constant text, 64-bit integers, doubles, or fixed-width strings, each optionally with
// a mask of the records that carry it. join() writes them record after record into one bytes object.
// Doubles are written as the shortest text that reads back to the same double (std::to_chars, or the
// digits of an integral value, without ".0"); numpy has no vectorised shortest formatting, and a Python string per
// number is what made the pure-numpy writer slow (see modelgen/nl/README.md).
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace {

constexpr Py_ssize_t kIntChars = 20;    // "-9223372036854775808"
constexpr Py_ssize_t kRealChars = 24;   // "-2.2250738585072014e-308"

struct Field {
  char kind = 0;        // 't' text, 'i' int64, 'f' double, 's' fixed-width strings
  Py_buffer data{};     // the text, or one item per record ('s': width bytes per record, NUL-padded)
  Py_buffer mask{};     // uint8 per record, nonzero = the record carries this field
  bool has_mask = false;
  Py_ssize_t width = 0; // 's': bytes per record
};

// Releases every buffer taken so far, whatever happened.
struct Fields {
  std::vector<Field> items;
  ~Fields() {
    for (Field& f : items) {
      if (f.data.obj) PyBuffer_Release(&f.data);
      if (f.has_mask) PyBuffer_Release(&f.mask);
    }
  }
};

// One (kind, data, mask, width) tuple into f; sets a Python error and returns false when it is malformed.
bool parse_field(PyObject* item, Py_ssize_t n, Field& f) {
  int kind = 0;
  PyObject* mask = nullptr;
  Py_ssize_t width = 0;
  if (!PyArg_ParseTuple(item, "Cy*On", &kind, &f.data, &mask, &width)) return false;
  f.kind = static_cast<char>(kind);
  f.width = width;
  Py_ssize_t need = 0;
  switch (f.kind) {
    case 't': need = 0; break;
    case 'i': need = n * static_cast<Py_ssize_t>(sizeof(int64_t)); break;
    case 'f': need = n * static_cast<Py_ssize_t>(sizeof(double)); break;
    case 's': need = n * width; break;
    default: PyErr_Format(PyExc_ValueError, "unknown field kind '%c'", kind); return false;
  }
  if (f.kind != 't' && f.data.len != need) {
    PyErr_Format(PyExc_ValueError, "field '%c' holds %zd bytes, %zd records need %zd", kind, f.data.len, n, need);
    return false;
  }
  if (mask != Py_None) {
    if (PyObject_GetBuffer(mask, &f.mask, PyBUF_SIMPLE) != 0) return false;
    f.has_mask = true;
    if (f.mask.len != n) {
      PyErr_Format(PyExc_ValueError, "mask of %zd bytes for %zd records", f.mask.len, n);
      return false;
    }
  }
  return true;
}

// The most bytes the fields can take: the output is allocated once, then shrunk.
Py_ssize_t upper_bound(const std::vector<Field>& fields, Py_ssize_t n) {
  Py_ssize_t per_record = 0;
  for (const Field& f : fields) {
    switch (f.kind) {
      case 't': per_record += f.data.len; break;
      case 'i': per_record += kIntChars; break;
      case 'f': per_record += kRealChars; break;
      case 's': per_record += f.width; break;
    }
  }
  return per_record * n;
}

// Decimal digits of v at out (two digits per table lookup); returns the end.
char* write_unsigned(char* out, uint64_t v) {
  static const char pairs[] =
      "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
      "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
      "8081828384858687888990919293949596979899";
  char digits[kIntChars];
  char* p = digits + kIntChars;
  while (v >= 100) {
    const unsigned pair = static_cast<unsigned>(v % 100) * 2;
    v /= 100;
    *--p = pairs[pair + 1];
    *--p = pairs[pair];
  }
  if (v >= 10) {
    *--p = pairs[v * 2 + 1];
    *--p = pairs[v * 2];
  } else {
    *--p = static_cast<char>('0' + v);
  }
  const size_t len = static_cast<size_t>(digits + kIntChars - p);
  std::memcpy(out, p, len);
  return out + len;
}

char* write_int(char* out, int64_t v) {
  if (v < 0) {
    *out++ = '-';
    return write_unsigned(out, 0 - static_cast<uint64_t>(v));
  }
  return write_unsigned(out, static_cast<uint64_t>(v));
}

// Shortest round-trip text of doubles, remembered per bit pattern: models repeat their
// coefficients (collocation weights, time fractions), so most numbers are found here.
class RealWriter {
 public:
  char* write(char* out, double v) {
    // integral values below 2^53 in magnitude are their digits (-0.0 keeps its sign below)
    if (v == static_cast<double>(static_cast<int64_t>(v)) && std::fabs(v) < 9007199254740992.0 &&
        !(v == 0 && std::signbit(v)))
      return write_int(out, static_cast<int64_t>(v));
    uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    Entry& e = table_[(bits * 0x9E3779B97F4A7C15ull) >> (64 - kTableBits)];
    if (e.len == 0 || e.bits != bits) {
      e.bits = bits;
      e.len = static_cast<uint8_t>(std::to_chars(e.text, e.text + kRealChars, v).ptr - e.text);
    }
    std::memcpy(out, e.text, e.len);
    return out + e.len;
  }

 private:
  static constexpr int kTableBits = 12;
  struct Entry {
    uint64_t bits = 0;
    uint8_t len = 0;
    char text[kRealChars];
  };
  std::vector<Entry> table_ = std::vector<Entry>(size_t{1} << kTableBits);
};

// Writes record after record, field after field; returns the end of the text.
char* write_records(const std::vector<Field>& fields, Py_ssize_t n, char* out) {
  RealWriter reals;
  for (Py_ssize_t r = 0; r < n; ++r) {
    for (const Field& f : fields) {
      if (f.has_mask && !static_cast<const uint8_t*>(f.mask.buf)[r]) continue;
      switch (f.kind) {
        case 't': {
          const char* text = static_cast<const char*>(f.data.buf);
          if (f.data.len <= 4) {   // the usual "\n", " ", "n", "v": no call
            for (Py_ssize_t k = 0; k < f.data.len; ++k) *out++ = text[k];
          } else {
            std::memcpy(out, text, static_cast<size_t>(f.data.len));
            out += f.data.len;
          }
          break;
        }
        case 'i':
          out = write_int(out, static_cast<const int64_t*>(f.data.buf)[r]);
          break;
        case 'f':
          out = reals.write(out, static_cast<const double*>(f.data.buf)[r]);
          break;
        case 's': {
          const char* s = static_cast<const char*>(f.data.buf) + r * f.width;
          const size_t len = strnlen(s, static_cast<size_t>(f.width));
          std::memcpy(out, s, len);
          out += len;
          break;
        }
      }
    }
  }
  return out;
}

PyObject* join(PyObject*, PyObject* args) {
  Py_ssize_t n = 0;
  PyObject* list = nullptr;
  if (!PyArg_ParseTuple(args, "nO!", &n, &PyList_Type, &list)) return nullptr;
  if (n < 0) return PyErr_Format(PyExc_ValueError, "negative record count %zd", n);
  Fields fields;
  fields.items.resize(static_cast<size_t>(PyList_GET_SIZE(list)));
  for (Py_ssize_t i = 0; i < PyList_GET_SIZE(list); ++i)
    if (!parse_field(PyList_GET_ITEM(list, i), n, fields.items[static_cast<size_t>(i)])) return nullptr;
  const Py_ssize_t bound = upper_bound(fields.items, n);
  PyObject* text = PyBytes_FromStringAndSize(nullptr, bound);
  if (!text) return nullptr;
  char* begin = PyBytes_AS_STRING(text);
  char* stop = nullptr;
  Py_BEGIN_ALLOW_THREADS
  stop = write_records(fields.items, n, begin);
  Py_END_ALLOW_THREADS
  if (_PyBytes_Resize(&text, stop - begin) != 0) return nullptr;
  return text;
}

PyMethodDef methods[] = {
    {"join", join, METH_VARARGS,
     "join(n, fields) -> bytes: n records of fields side by side; each field is "
     "(kind, data, mask or None, width) with kind 't' text, 'i' int64, 'f' double (shortest "
     "round-trip text) or 's' strings of `width` bytes, NUL-padded."},
    {nullptr, nullptr, 0, nullptr},
};

PyModuleDef module = {PyModuleDef_HEAD_INIT, "_textformat",
                      "The formatting loop of the text .nl writer.", -1, methods};

}  // namespace

PyMODINIT_FUNC PyInit__textformat() { return PyModule_Create(&module); }
