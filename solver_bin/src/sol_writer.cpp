// sol_writer.cpp - writes AMPL .sol files.
#include "sol_writer.hpp"

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

namespace nlsolve {

namespace {

// Option values written after "Options": the header's values, padded to the three that
// every .sol reader expects.
std::vector<long> padded_options(const SolData& s) {
  std::vector<long> o = s.options;
  while (o.size() < 3) o.push_back(0);
  if (o.size() > 9) o.resize(9);
  return o;
}

std::string clean_message(const std::string& msg) {
  // No empty line may occur inside the message (an empty line ends it in the text format).
  std::string out;
  size_t i = 0;
  while (i <= msg.size()) {
    size_t e = msg.find('\n', i);
    if (e == std::string::npos) e = msg.size();
    std::string line = msg.substr(i, e - i);
    if (!line.empty()) {
      out += line;
      out += '\n';
    }
    i = e + 1;
  }
  if (out.empty()) out = "(no message)\n";
  return out;
}

// One number and a newline, in the shortest form that reads back to the same double (as AMPL's
// library writes them); several times faster than printf, which matters for large .sol files.
void put_real_line(FILE* f, double v) {
  char buf[40];
  std::to_chars_result r = std::to_chars(buf, buf + sizeof buf - 1, v);
  *r.ptr++ = '\n';
  std::fwrite(buf, 1, static_cast<size_t>(r.ptr - buf), f);
}

// "suffix kind n namelen tablen tablines", the name, then one "index value" line per entry;
// namelen counts the terminating NUL, as AMPL's library writes it (no table here).
void write_suffix_text(FILE* f, const Suffix& x) {
  std::fprintf(f, "suffix %d %d %d 0 0\n%s\n", x.kind, static_cast<int>(x.index.size()),
               static_cast<int>(x.name.size()) + 1, x.name.c_str());
  for (size_t k = 0; k < x.index.size(); ++k) {
    if (x.kind & SUFFIX_REAL) {
      std::fprintf(f, "%d ", x.index[k]);
      put_real_line(f, x.value[k]);
    } else {
      std::fprintf(f, "%d %d\n", x.index[k], static_cast<int>(x.value[k]));
    }
  }
}

bool finish(FILE* f, const std::string& tmp, const std::string& path) {
  bool ok = fflush(f) == 0 && !ferror(f);
  ok = (fclose(f) == 0) && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    return false;
  }
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

}  // namespace

bool write_sol_text(const std::string& path, const SolData& s) {
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) return false;
  std::fputs(clean_message(s.message).c_str(), f);
  std::fputs("\n", f);
  std::vector<long> o = padded_options(s);
  bool vb = s.has_vbtol && o.size() >= 2 && o[1] == 3;
  std::fprintf(f, "Options\n%d\n", static_cast<int>(o.size()) + (vb ? 2 : 0));
  for (long v : o) std::fprintf(f, "%ld\n", v);
  std::fprintf(f, "%d\n%d\n%d\n%d\n", s.ncon, static_cast<int>(s.duals.size()), s.nvar,
               static_cast<int>(s.primals.size()));
  if (vb) put_real_line(f, s.vbtol);
  for (double d : s.duals) put_real_line(f, d);
  for (double x : s.primals) put_real_line(f, x);
  std::fprintf(f, "objno %d %d\n", s.objno, s.solve_result_num);
  for (const Suffix& x : s.suffixes) write_suffix_text(f, x);
  return finish(f, tmp, path);
}

namespace {
// One Fortran-style unformatted record: int32 length, payload, int32 length.
void record(FILE* f, const void* data, uint32_t len) {
  std::fwrite(&len, 4, 1, f);
  if (len) std::fwrite(data, 1, len, f);
  std::fwrite(&len, 4, 1, f);
}

void append32(std::string& rec, int32_t v) { rec.append(reinterpret_cast<const char*>(&v), 4); }

// One record as AMPL's library writes it: "\nSuffix\n", int32 kind, n, namelen, tablen, the name
// with its NUL, then n (int32 index, value) pairs with a double or int32 value, unpadded.
void write_suffix_binary(FILE* f, const Suffix& x) {
  std::string rec("\nSuffix\n");
  append32(rec, x.kind);
  append32(rec, static_cast<int32_t>(x.index.size()));
  append32(rec, static_cast<int32_t>(x.name.size()) + 1);
  append32(rec, 0);
  rec.append(x.name.c_str(), x.name.size() + 1);
  for (size_t k = 0; k < x.index.size(); ++k) {
    append32(rec, x.index[k]);
    if (x.kind & SUFFIX_REAL) rec.append(reinterpret_cast<const char*>(&x.value[k]), 8);
    else append32(rec, static_cast<int32_t>(x.value[k]));
  }
  record(f, rec.data(), static_cast<uint32_t>(rec.size()));
}
}  // namespace

bool write_sol_binary(const std::string& path, const SolData& s) {
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return false;
  record(f, "binary", 6);
  std::string msg = clean_message(s.message);
  if (!msg.empty() && msg.back() == '\n') msg.pop_back();
  record(f, msg.data(), static_cast<uint32_t>(msg.size()));
  record(f, "", 0);   // end of the message
  std::vector<long> o = padded_options(s);
  bool vb = s.has_vbtol && o.size() >= 2 && o[1] == 3;
  std::string rec("Options");
  append32(rec, static_cast<int32_t>(o.size()) + (vb ? 2 : 0));
  for (long v : o) append32(rec, static_cast<int32_t>(v));
  append32(rec, s.ncon);
  append32(rec, static_cast<int32_t>(s.duals.size()));
  append32(rec, s.nvar);
  append32(rec, static_cast<int32_t>(s.primals.size()));
  if (vb) rec.append(reinterpret_cast<const char*>(&s.vbtol), 8);
  record(f, rec.data(), static_cast<uint32_t>(rec.size()));
  record(f, s.duals.data(), static_cast<uint32_t>(s.duals.size() * 8));
  record(f, s.primals.data(), static_cast<uint32_t>(s.primals.size() * 8));
  int32_t objno[2] = {s.objno, s.solve_result_num};
  record(f, objno, 8);
  for (const Suffix& x : s.suffixes) write_suffix_binary(f, x);
  return finish(f, tmp, path);
}

}  // namespace nlsolve
