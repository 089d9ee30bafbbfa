// nl_reader.cpp - AMPL .nl reader (text and binary), written for modelgen's Ipopt driver.
//
// One Reader class hides the difference between the two formats: in the text format a
// "record" is a line (tokens separated by blanks, '#' starts a comment); in the binary format
// segment keys and expression keys are single bytes, integers are 4 bytes and reals 8 bytes
// in the byte order of header line 6 (arith 1 = little endian, 2 = big endian).
// Nothing here recurses on the expression depth: expressions are read token by token and the
// tree is built with an explicit stack, so hostile input cannot overflow the C++ stack.
#include "nl_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <sys/stat.h>

namespace nlsolve {

const char* opcode_name(int op) {
  switch (op) {
    case 0: return "plus";
    case 1: return "minus";
    case 2: return "mult";
    case 3: return "div";
    case 4: return "rem";
    case 5: return "pow";
    case 6: return "less";
    case 11: return "min";
    case 12: return "max";
    case 13: return "floor";
    case 14: return "ceil";
    case 15: return "abs";
    case 16: return "neg";
    case 20: return "or";
    case 21: return "and";
    case 22: return "lt";
    case 23: return "le";
    case 24: return "eq";
    case 28: return "ge";
    case 29: return "gt";
    case 30: return "ne";
    case 34: return "not";
    case 35: return "if-then-else";
    case 37: return "tanh";
    case 38: return "tan";
    case 39: return "sqrt";
    case 40: return "sinh";
    case 41: return "sin";
    case 42: return "log10";
    case 43: return "log";
    case 44: return "exp";
    case 45: return "cosh";
    case 46: return "cos";
    case 47: return "atanh";
    case 48: return "atan2";
    case 49: return "atan";
    case 50: return "asinh";
    case 51: return "asin";
    case 52: return "acosh";
    case 53: return "acos";
    case 54: return "sumlist";
    case 55: return "intdiv";
    case 56: return "precision";
    case 57: return "round";
    case 58: return "trunc";
    case 59: return "count";
    case 60: return "numberof";
    case 61: return "numberofs";
    case 62: return "atleast";
    case 63: return "atmost";
    case 64: return "piecewise-linear";
    case 65: return "ifs";
    case 66: return "exactly";
    case 67: return "not atleast";
    case 68: return "not atmost";
    case 69: return "not exactly";
    case 70: return "forall";
    case 71: return "exists";
    case 72: return "implies";
    case 73: return "iff";
    case 74: return "alldiff";
    case 75: return "not alldiff";
    case 76: return "pow (constant exponent)";
    case 77: return "square";
    case 78: return "pow (constant base)";
    default: return "";
  }
}

namespace {

// Printable form of file text for messages: at most 40 characters, other bytes as \xNN.
std::string printable(const char* b, const char* e) {
  std::string out;
  for (const char* p = b; p < e && out.size() < 40; ++p) {
    unsigned char c = static_cast<unsigned char>(*p);
    if (c >= 32 && c < 127) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  if (e - b > 40) out += "...";
  return out;
}

// Arity of a supported opcode: 1, 2, or -1 for n-ary (count follows); 0 = not supported.
int supported_arity(int op) {
  switch (op) {
    case 0: case 1: case 2: case 3: case 5: case 48: case 76: case 78:
      return 2;
    case 15: case 16: case 77:
      return 1;
    case 54:
      return -1;
    default:
      if (op >= 37 && op <= 53) return 1;
      return 0;
  }
}

const double kInf = std::numeric_limits<double>::infinity();

class Reader {
 public:
  Reader(const std::string& name, const char* data, size_t size, const HeaderCallback& on_header)
      : name_(name), p_(data), n_(size), on_header_(on_header) {}

  Problem read() {
    prob_.path = name_;
    read_header();
    if (on_header_) on_header_(prob_);
    read_segments();
    check_complete();
    return std::move(prob_);
  }

 private:
  std::string name_;
  const char* p_;
  size_t n_;
  const HeaderCallback& on_header_;
  size_t pos_ = 0;         // text: start of the next unread line; binary: next byte
  bool binary_ = false;
  bool swap_ = false;
  long line_ = 0;          // text: number of the current line (1-based)
  const char* cur_ = nullptr;  // text: cursor in the current line
  const char* eol_ = nullptr;  // text: end of the current line (comment stripped)
  size_t rec_off_ = 0;     // binary: offset where the current item started
  std::string seg_;        // the segment being read, for messages
  Problem prob_;

  // ---------------------------------------------------------------- errors
  std::string where() const {
    std::ostringstream os;
    if (binary_) os << "offset " << rec_off_;
    else os << "line " << line_;
    return os.str();
  }
  [[noreturn]] void fail(const std::string& msg) const {
    std::ostringstream os;
    os << name_ << ": " << where() << ": " << msg;
    if (!seg_.empty()) os << " (in " << seg_ << ")";
    throw NlError(os.str());
  }

  // ---------------------------------------------------------------- text lines
  // Loads the next line; returns false at end of file.  Comments and trailing blanks are cut.
  bool load_line(bool skip_blank) {
    for (;;) {
      if (pos_ >= n_) return false;
      const char* b = p_ + pos_;
      const char* e = static_cast<const char*>(memchr(b, '\n', n_ - pos_));
      size_t len = e ? static_cast<size_t>(e - b) : n_ - pos_;
      pos_ += len + (e ? 1 : 0);
      ++line_;
      const char* hash = static_cast<const char*>(memchr(b, '#', len));
      const char* end = hash ? hash : b + len;
      while (end > b && (end[-1] == ' ' || end[-1] == '\t' || end[-1] == '\r')) --end;
      cur_ = b;
      eol_ = end;
      if (!skip_blank || end > b) return true;
    }
  }
  void skip_blanks() {
    while (cur_ < eol_ && (*cur_ == ' ' || *cur_ == '\t')) ++cur_;
  }

  // ---------------------------------------------------------------- binary bytes
  void need(size_t k) {
    if (n_ - pos_ < k || pos_ > n_) {
      rec_off_ = pos_;
      fail("unexpected end of file");
    }
  }
  uint32_t raw32() {
    need(4);
    uint32_t v;
    memcpy(&v, p_ + pos_, 4);
    pos_ += 4;
    if (swap_) v = __builtin_bswap32(v);
    return v;
  }

  // ---------------------------------------------------------------- common API
  void begin_rec() {
    if (binary_) {
      rec_off_ = pos_;
      return;
    }
    if (!load_line(true)) fail("unexpected end of file");
  }
  int get_key() {
    if (binary_) {
      need(1);
      return static_cast<unsigned char>(p_[pos_++]);
    }
    if (cur_ >= eol_) fail("empty line");
    return static_cast<unsigned char>(*cur_++);
  }
  long get_int() {
    if (binary_) return static_cast<int32_t>(raw32());
    skip_blanks();
    if (cur_ >= eol_) fail("missing integer");
    char buf[32];
    size_t k = 0;
    const char* s = cur_;
    if (s < eol_ && (*s == '-' || *s == '+')) buf[k++] = *s++;
    while (s < eol_ && *s >= '0' && *s <= '9' && k < sizeof(buf) - 1) buf[k++] = *s++;
    buf[k] = 0;
    if (k == 0 || (k == 1 && (buf[0] == '-' || buf[0] == '+'))) fail("expected an integer");
    if (s < eol_ && *s != ' ' && *s != '\t') fail("expected an integer");
    errno = 0;
    long v = strtol(buf, nullptr, 10);
    if (errno || v > 2147483647L || v < -2147483647L) fail("integer out of range");
    cur_ = s;
    return v;
  }
  double get_real() {
    if (binary_) {
      need(8);
      uint64_t u;
      memcpy(&u, p_ + pos_, 8);
      pos_ += 8;
      if (swap_) u = __builtin_bswap64(u);
      double d;
      memcpy(&d, &u, 8);
      if (std::isnan(d)) fail("NaN in the file");
      return d;
    }
    skip_blanks();
    if (cur_ >= eol_) fail("missing number");
    char buf[64];
    size_t len = 0;
    const char* s = cur_;
    while (s < eol_ && *s != ' ' && *s != '\t') {
      if (len >= sizeof(buf) - 1) fail("number too long");
      buf[len++] = *s++;
    }
    buf[len] = 0;
    char* end = nullptr;
    double d = strtod(buf, &end);
    if (end != buf + len) fail("bad number '" + printable(buf, buf + len) + "'");
    if (std::isnan(d)) fail("NaN in the file");
    cur_ = s;
    return d;
  }
  void end_rec() {
    if (binary_) return;
    skip_blanks();
    if (cur_ < eol_) fail("unexpected text '" + printable(cur_, eol_) + "'");
  }
  // A count that must fit in what is left of the file (each item takes at least one byte).
  long get_count(const char* what, long max_allowed) {
    long c = get_int();
    if (c < 0) fail(std::string("negative ") + what);
    if (c > max_allowed) {
      std::ostringstream os;
      os << what << " " << c << " exceeds " << max_allowed;
      fail(os.str());
    }
    if (static_cast<size_t>(c) > n_) fail(std::string(what) + " larger than the file");
    return c;
  }

  // ---------------------------------------------------------------- header
  std::vector<long> header_ints(int lineno, size_t min_count, const char* what) {
    if (!load_line(false)) fail(std::string("unexpected end of file in the header (line ") +
                                std::to_string(lineno) + ": " + what + ")");
    std::vector<long> v;
    while (true) {
      skip_blanks();
      if (cur_ >= eol_) break;
      v.push_back(get_int());
    }
    if (v.size() < min_count) {
      std::ostringstream os;
      os << "header line " << lineno << " (" << what << ") needs " << min_count
         << " numbers, has " << v.size();
      fail(os.str());
    }
    for (long x : v)
      if (x < 0) fail(std::string("negative count in header line ") + std::to_string(lineno));
    return v;
  }

  void read_header() {
    seg_ = "header";
    if (n_ == 0) {
      line_ = 1;
      fail("empty file");
    }
    if (!load_line(false)) fail("empty file");
    if (cur_ >= eol_ || (*cur_ != 'g' && *cur_ != 'b'))
      fail("not an .nl file: the first line must start with 'g' (text) or 'b' (binary)");
    binary_ = false;
    bool is_binary = *cur_ == 'b';
    prob_.binary = is_binary;
    ++cur_;
    skip_blanks();
    if (cur_ < eol_) {
      long k = get_int();
      if (k < 0 || k > 9) fail("bad option count in header line 1");
      for (long i = 0; i < k; ++i) {
        skip_blanks();
        if (cur_ >= eol_) break;
        prob_.ampl_options.push_back(get_int());
      }
      if (prob_.ampl_options.size() >= 2 && prob_.ampl_options[1] == 3) {
        skip_blanks();
        if (cur_ < eol_) {
          prob_.vbtol = get_real();
          prob_.has_vbtol = true;
        }
      }
      // anything else on line 1 (problem name etc.) is tolerated
    }
    Problem& P = prob_;
    auto l2 = header_ints(2, 3, "vars, constraints, objectives, ranges, eqns");
    P.n = static_cast<int>(l2[0]);
    P.m = static_cast<int>(l2[1]);
    P.nobj = static_cast<int>(l2[2]);
    P.nranges = l2.size() > 3 ? static_cast<int>(l2[3]) : 0;
    P.neqns = l2.size() > 4 ? static_cast<int>(l2[4]) : 0;
    P.nlogical = l2.size() > 5 ? static_cast<int>(l2[5]) : 0;
    auto l3 = header_ints(3, 2, "nonlinear constraints, objectives");
    P.nlc = static_cast<int>(l3[0]);
    P.nlo = static_cast<int>(l3[1]);
    bool compl_ = (l3.size() > 2 && l3[2] > 0) || (l3.size() > 3 && l3[3] > 0);
    auto l4 = header_ints(4, 2, "network constraints");
    (void)l4;
    auto l5 = header_ints(5, 2, "nonlinear vars in constraints, objectives, both");
    P.nlvc = static_cast<int>(l5[0]);
    P.nlvo = static_cast<int>(l5[1]);
    P.nlvb = l5.size() > 2 ? static_cast<int>(l5[2]) : 0;
    auto l6 = header_ints(6, 2, "linear network variables; functions; arith, flags");
    P.nfunc = static_cast<int>(l6[1]);
    P.arith = l6.size() > 2 ? static_cast<int>(l6[2]) : 0;
    P.flags = l6.size() > 3 ? static_cast<int>(l6[3]) : 0;
    auto l7 = header_ints(7, 2, "discrete variables");
    long ndiscrete = 0;
    for (long x : l7) {
      if (x < 0) fail("negative count of integer variables (header line 7)");
      ndiscrete += x;
    }
    if (ndiscrete > P.n) fail("more integer and binary variables (header line 7) than variables");
    P.nbinary = static_cast<int>(l7[0]);
    P.ninteger = static_cast<int>(ndiscrete - l7[0]);
    auto l8 = header_ints(8, 2, "nonzeros in Jacobian, gradients");
    P.nzc = static_cast<int>(l8[0]);
    P.nzo = static_cast<int>(l8[1]);
    auto l9 = header_ints(9, 2, "max name lengths");
    P.maxrowname = static_cast<int>(l9[0]);
    P.maxcolname = static_cast<int>(l9[1]);
    auto l10 = header_ints(10, 5, "common exprs");
    for (int i = 0; i < 5; ++i) P.ncommon[i] = static_cast<int>(l10[i]);

    // Refusals (clear messages, before reading the body).
    if (P.nlogical > 0) fail("logical constraints are not supported (header line 2)");
    if (compl_) fail("complementarity constraints are not supported (header line 3)");
    if (P.nfunc > 0) fail("imported functions are not supported (header line 6)");
    // Size sanity: every variable, constraint, objective and defined variable needs at
    // least one byte of body, so larger counts mean a corrupt header.
    size_t body = n_ - pos_;
    long sizes[] = {P.n, P.m, P.nobj, static_cast<long>(P.nv()), P.nzc, P.nzo};
    const char* names[] = {"variables", "constraints", "objectives", "defined variables",
                           "Jacobian nonzeros", "gradient nonzeros"};
    for (int i = 0; i < 6; ++i)
      if (static_cast<size_t>(sizes[i]) > body) {
        std::ostringstream os;
        os << "header says " << sizes[i] << " " << names[i] << ", more than the " << body
           << "-byte body can hold";
        fail(os.str());
      }
    if (static_cast<long>(P.n) + P.nv() > 2147483000L) fail("too many variables");
    if (P.nranges > P.m || P.neqns > P.m) fail("header: more ranges or equalities than constraints");
    if (P.nlc > P.m || P.nlo > P.nobj) fail("header: more nonlinear rows than rows");

    if (is_binary) {
      binary_ = true;
      if (P.arith == 2) swap_ = true;       // big-endian file on this little-endian host
      else if (P.arith != 0 && P.arith != 1) fail("unsupported arithmetic kind in header line 6");
    }
    seg_.clear();

    P.xl.assign(P.n, -kInf);
    P.xu.assign(P.n, kInf);
    P.gl.assign(P.m, -kInf);
    P.gu.assign(P.m, kInf);
    P.x0.assign(P.n, 0.0);
    P.has_x0.assign(P.n, 0);
    P.y0.assign(P.m, 0.0);
    P.has_y0.assign(P.m, 0);
    P.con_expr.assign(P.m, -1);
    P.obj_expr.assign(P.nobj, -1);
    P.obj_sense.assign(P.nobj, 0);
    P.con_lin.assign(P.m, {});
    P.obj_lin.assign(P.nobj, {});
    P.defvars.assign(P.nv(), DefVar());
  }

  // ---------------------------------------------------------------- expressions
  struct Tok {
    int op;
    int nargs;
    int idx;
    double c;
  };
  std::vector<Tok> toks_;
  std::vector<int> stack_;

  int parse_expr() {
    Problem& P = prob_;
    const long nvt = static_cast<long>(P.n) + P.nv();
    toks_.clear();
    long needed = 1;
    while (needed > 0) {
      begin_rec();
      int key = get_key();
      Tok t{OP_NUM, 0, 0, 0.0};
      switch (key) {
        case 'n':
          t.c = get_real();
          break;
        case 's':
          if (binary_) {
            need(2);
            uint16_t u;
            memcpy(&u, p_ + pos_, 2);
            pos_ += 2;
            if (swap_) u = __builtin_bswap16(u);
            t.c = static_cast<int16_t>(u);
          } else {
            t.c = static_cast<double>(get_int());
          }
          break;
        case 'l':
          t.c = static_cast<double>(get_int());   // 4-byte integer constant
          break;
        case 'v': {
          long v = get_int();
          if (v < 0 || v >= nvt) {
            std::ostringstream os;
            os << "variable index v" << v << " out of range (" << nvt
               << " variables and defined variables)";
            fail(os.str());
          }
          if (v >= P.n && !P.defvars[v - P.n].defined)
            fail("defined variable v" + std::to_string(v) + " used before its V segment");
          t.op = OP_VAR;
          t.idx = static_cast<int>(v);
          break;
        }
        case 'o': {
          long op = get_int();
          int ar = (op >= 0 && op < 100) ? supported_arity(static_cast<int>(op)) : 0;
          if (ar == 0) {
            const char* nm = (op >= 0 && op < 100) ? opcode_name(static_cast<int>(op)) : "";
            if (*nm)
              fail("operator o" + std::to_string(op) + " (" + nm +
                   ") is not supported: only smooth NLP operators are");
            fail("unknown operator o" + std::to_string(op));
          }
          t.op = static_cast<int>(op);
          if (ar < 0) {
            long cnt;
            if (binary_) {
              cnt = get_int();
            } else {
              end_rec();
              begin_rec();
              cnt = get_int();
            }
            if (cnt < 1) fail("sumlist needs at least one operand");
            if (static_cast<size_t>(cnt) > n_) fail("operand count larger than the file");
            t.nargs = static_cast<int>(cnt);
          } else {
            t.nargs = ar;
          }
          break;
        }
        case 'f':
          fail("imported function calls are not supported");
        case 'h':
          fail("string arguments (imported functions) are not supported");
        default: {
          std::ostringstream os;
          if (key >= 32 && key < 127) os << "unknown expression token '" << static_cast<char>(key) << "'";
          else os << "unknown expression token byte " << key;
          fail(os.str());
        }
      }
      end_rec();
      needed += t.nargs - 1;
      toks_.push_back(t);
      if (toks_.size() > n_) fail("expression longer than the file");
    }
    // Build the tree right to left.
    ExprPool& E = P.pool;
    stack_.clear();
    for (size_t i = toks_.size(); i-- > 0;) {
      const Tok& t = toks_[i];
      ENode nd;
      nd.op = t.op;
      nd.idx = t.idx;
      nd.c = t.c;
      nd.nk = t.nargs;
      nd.k0 = static_cast<int>(E.kids.size());
      for (int k = 0; k < t.nargs; ++k) {
        E.kids.push_back(stack_.back());   // by construction the stack holds enough operands
        stack_.pop_back();
      }
      if (E.nodes.size() >= 2147483000u) fail("too many expression nodes");
      E.nodes.push_back(nd);
      stack_.push_back(static_cast<int>(E.nodes.size() - 1));
    }
    return stack_.back();
  }

  // ---------------------------------------------------------------- segments
  void read_bounds(bool cons) {
    Problem& P = prob_;
    int cnt = cons ? P.m : P.n;
    for (int i = 0; i < cnt; ++i) {
      begin_rec();
      int code;
      if (binary_) {
        code = get_key() - '0';
      } else {
        long c = get_int();
        code = (c >= 0 && c <= 9) ? static_cast<int>(c) : -1;
      }
      double lo = -kInf, hi = kInf;
      switch (code) {
        case 0: lo = get_real(); hi = get_real(); break;
        case 1: hi = get_real(); break;
        case 2: lo = get_real(); break;
        case 3: break;
        case 4: lo = hi = get_real(); break;
        case 5:
          if (cons) fail("complementarity constraints are not supported");
          fail("bound code 5 is not valid for a variable");
        default:
          fail("bad bound code");
      }
      end_rec();
      if (cons) {
        P.gl[i] = lo;
        P.gu[i] = hi;
      } else {
        P.xl[i] = lo;
        P.xu[i] = hi;
      }
    }
  }

  void read_linear(std::vector<LinTerm>& out, long cnt, std::vector<int>& stamp, int tag) {
    out.clear();
    out.reserve(cnt);
    for (long k = 0; k < cnt; ++k) {
      begin_rec();
      long v = get_int();
      double a = get_real();
      end_rec();
      if (v < 0 || v >= prob_.n) fail("variable index " + std::to_string(v) + " out of range");
      if (stamp[v] == tag) fail("variable " + std::to_string(v) + " listed twice");
      stamp[v] = tag;
      out.push_back({static_cast<int>(v), a});
    }
  }

  // An S segment: "S<kind> <count> <name>" then count "index value" lines (binary: the name
  // as a length and its bytes).  Integer values are kept as doubles.
  Suffix read_suffix() {
    const Problem& P = prob_;
    Suffix s;
    long kind = get_int();
    if (kind < 0 || kind > 15) fail("bad suffix kind");
    s.kind = static_cast<int>(kind);
    const long targets[4] = {P.n, P.m, P.nobj, 1};
    const long ntargets = targets[kind & SUFFIX_TARGET];
    long cnt = get_count("suffix entry count", 2147483000L);
    if (binary_) {
      long len = get_count("suffix name length", 1 << 20);
      need(len);
      s.name.assign(p_ + pos_, len);
      pos_ += len;
    } else {
      skip_blanks();
      s.name.assign(cur_, eol_);
      cur_ = eol_;
    }
    if (s.name.empty()) fail("suffix without a name");
    s.index.reserve(std::min(cnt, ntargets));
    s.value.reserve(std::min(cnt, ntargets));
    for (long k = 0; k < cnt; ++k) {
      begin_rec();
      long i = get_int();
      double v = (kind & SUFFIX_REAL) ? get_real() : static_cast<double>(get_int());
      end_rec();
      if (i < 0 || i >= ntargets) fail("suffix index out of range");
      s.index.push_back(static_cast<int>(i));
      s.value.push_back(v);
    }
    return s;
  }

  void read_segments() {
    Problem& P = prob_;
    std::vector<char> seen_c(P.m, 0), seen_o(P.nobj, 0), seen_j(P.m, 0), seen_g(P.nobj, 0);
    bool seen_r = false, seen_b = false, seen_k = false;
    std::vector<int> stamp(P.n, -1);
    int tag = 0;
    long nz_j = 0, nz_g = 0;
    std::vector<long> kcum;
    std::vector<long> colcount(P.n, 0);
    for (;;) {
      seg_.clear();
      int key;
      if (binary_) {
        if (pos_ >= n_) break;
        rec_off_ = pos_;
        key = static_cast<unsigned char>(p_[pos_++]);
      } else {
        if (!load_line(true)) break;
        key = static_cast<unsigned char>(*cur_++);
      }
      switch (key) {
        case 'C': {
          long i = get_int();
          end_rec();
          seg_ = "C" + std::to_string(i);
          if (i < 0 || i >= P.m) fail("constraint index out of range (header says " + std::to_string(P.m) + " constraints)");
          if (seen_c[i]) fail("duplicate C segment");
          seen_c[i] = 1;
          P.con_expr[i] = parse_expr();
          break;
        }
        case 'O': {
          long i = get_int();
          long s = get_int();
          end_rec();
          seg_ = "O" + std::to_string(i);
          if (i < 0 || i >= P.nobj) fail("objective index out of range (header says " + std::to_string(P.nobj) + " objectives)");
          if (s != 0 && s != 1) fail("objective sense must be 0 or 1");
          if (seen_o[i]) fail("duplicate O segment");
          seen_o[i] = 1;
          P.obj_sense[i] = static_cast<int>(s);
          P.obj_expr[i] = parse_expr();
          break;
        }
        case 'V': {
          long i = get_int();
          long j = get_int();
          long k = get_int();
          end_rec();
          (void)k;
          seg_ = "V" + std::to_string(i);
          if (i < P.n || i >= static_cast<long>(P.n) + P.nv())
            fail("defined variable index out of range (header says " + std::to_string(P.nv()) + " common expressions)");
          DefVar& d = P.defvars[i - P.n];
          if (d.defined) fail("duplicate V segment");
          if (j < 0 || j > P.n) fail("bad linear term count");
          read_linear(d.lin, j, stamp, ++tag);
          d.expr = parse_expr();
          d.defined = true;
          break;
        }
        case 'd':
        case 'x': {
          bool dual = key == 'd';
          seg_ = dual ? "d segment" : "x segment";
          long cnt = get_count("entry count", dual ? P.m : P.n);
          end_rec();
          for (long k = 0; k < cnt; ++k) {
            begin_rec();
            long i = get_int();
            double v = get_real();
            end_rec();
            if (i < 0 || i >= (dual ? P.m : P.n)) fail("index " + std::to_string(i) + " out of range");
            if (dual) {
              P.y0[i] = v;
              P.has_y0[i] = 1;
            } else {
              P.x0[i] = v;
              P.has_x0[i] = 1;
            }
          }
          break;
        }
        case 'r':
          end_rec();
          seg_ = "r segment";
          if (seen_r) fail("duplicate r segment");
          seen_r = true;
          read_bounds(true);
          break;
        case 'b':
          end_rec();
          seg_ = "b segment";
          if (seen_b) fail("duplicate b segment");
          seen_b = true;
          read_bounds(false);
          break;
        case 'k': {
          seg_ = "k segment";
          long cnt = get_int();
          end_rec();
          if (seen_k) fail("duplicate k segment");
          seen_k = true;
          if (cnt != (P.n > 0 ? P.n - 1 : 0))
            fail("k segment has " + std::to_string(cnt) + " entries, expected n-1 = " + std::to_string(P.n > 0 ? P.n - 1 : 0));
          kcum.resize(cnt);
          long prev = 0;
          for (long k = 0; k < cnt; ++k) {
            begin_rec();
            long v = get_int();
            end_rec();
            if (v < prev || v > P.nzc) fail("k segment: cumulative counts must be nondecreasing and at most the Jacobian nonzeros");
            kcum[k] = prev = v;
          }
          break;
        }
        case 'J':
        case 'G': {
          bool jac = key == 'J';
          long i = get_int();
          seg_ = std::string(jac ? "J" : "G") + std::to_string(i);
          long cnt = get_count("entry count", P.n);
          end_rec();
          if (jac) {
            if (i < 0 || i >= P.m) fail("constraint index out of range");
            if (seen_j[i]) fail("duplicate J segment");
            seen_j[i] = 1;
            read_linear(P.con_lin[i], cnt, stamp, ++tag);
            for (const LinTerm& t : P.con_lin[i]) ++colcount[t.var];
            nz_j += cnt;
          } else {
            if (i < 0 || i >= P.nobj) fail("objective index out of range");
            if (seen_g[i]) fail("duplicate G segment");
            seen_g[i] = 1;
            read_linear(P.obj_lin[i], cnt, stamp, ++tag);
            nz_g += cnt;
          }
          break;
        }
        case 'S':
          seg_ = "S segment";
          P.suffixes.push_back(read_suffix());
          break;
        case 'F':
          fail("imported functions are not supported");
        case 'L':
          fail("logical constraints are not supported");
        default: {
          std::ostringstream os;
          if (key >= 32 && key < 127) os << "unknown segment '" << static_cast<char>(key) << "'";
          else os << "unknown segment byte " << key;
          fail(os.str());
        }
      }
    }
    seg_.clear();
    // Body against header.
    rec_off_ = pos_;
    for (int i = 0; i < P.m; ++i)
      if (!seen_c[i]) fail("constraint " + std::to_string(i) + " has no C segment (header says " + std::to_string(P.m) + " constraints)");
    for (int i = 0; i < P.nobj; ++i)
      if (!seen_o[i]) fail("objective " + std::to_string(i) + " has no O segment");
    for (int i = 0; i < P.nv(); ++i)
      if (!P.defvars[i].defined) fail("defined variable " + std::to_string(P.n + i) + " has no V segment");
    if (P.m > 0 && !seen_r) fail("missing r segment (constraint bounds)");
    if (P.n > 0 && !seen_b) fail("missing b segment (variable bounds)");
    if (nz_j != P.nzc)
      fail("header says " + std::to_string(P.nzc) + " Jacobian nonzeros, J segments have " + std::to_string(nz_j));
    if (nz_g != P.nzo)
      fail("header says " + std::to_string(P.nzo) + " gradient nonzeros, G segments have " + std::to_string(nz_g));
    if (seen_k) {
      long cum = 0;
      for (int j = 0; j + 1 < P.n; ++j) {
        cum += colcount[j];
        if (kcum[j] != cum) fail("k segment disagrees with the J segments at column " + std::to_string(j));
      }
    }
  }

  void check_complete() {}
};

}  // namespace

Problem read_nl_buffer(const std::string& name, const char* data, size_t size,
                       const HeaderCallback& on_header) {
  Reader r(name, data, size, on_header);
  return r.read();
}

Problem read_nl_file(const std::string& path, const HeaderCallback& on_header) {
  struct stat sb;
  if (stat(path.c_str(), &sb) != 0) throw NlError(path + ": cannot open file: " + std::strerror(errno));
  if (!S_ISREG(sb.st_mode)) throw NlError(path + ": not a regular file");
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw NlError(path + ": cannot open file: " + std::strerror(errno));
  std::string data;
  data.resize(static_cast<size_t>(sb.st_size));
  size_t got = data.empty() ? 0 : std::fread(&data[0], 1, data.size(), f);
  bool err = std::ferror(f);
  std::fclose(f);
  if (err || got != data.size()) throw NlError(path + ": read error");
  return read_nl_buffer(path, data.data(), data.size(), on_header);
}

}  // namespace nlsolve
