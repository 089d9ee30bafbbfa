// options.cpp - option words and their hand-over to Ipopt.
#include "options.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstdio>
#include <sstream>
#include <sys/stat.h>

namespace nlsolve {

namespace {
bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
}  // namespace

// Words end at white space outside quotes, so ipopt_options='linear_solver="ma27" x=1' keeps a quoted
// value whole, as ASL does; the quotes stay on the word and unquote() takes them off.
std::vector<std::string> split_words(const std::string& s) {
  std::vector<std::string> w;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && is_space(s[i])) ++i;
    if (i >= s.size()) break;
    size_t j = i;
    char quote = 0;
    while (j < s.size() && (quote || !is_space(s[j]))) {
      if (quote && s[j] == quote) quote = 0;
      else if (!quote && (s[j] == '"' || s[j] == '\'')) quote = s[j];
      ++j;
    }
    w.push_back(s.substr(i, j - i));
    i = j;
  }
  return w;
}

std::string unquote(const std::string& v) {
  if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front())
    return v.substr(1, v.size() - 2);
  return v;
}

namespace {
bool to_double(const std::string& v, double& d) {
  if (v.empty()) return false;
  char* e = nullptr;
  errno = 0;
  d = std::strtod(v.c_str(), &e);
  return e && *e == 0 && errno == 0;
}
bool to_int(const std::string& v, long& d) {
  if (v.empty()) return false;
  char* e = nullptr;
  errno = 0;
  d = std::strtol(v.c_str(), &e, 10);
  return e && *e == 0 && errno == 0;
}
}  // namespace

bool parse_option_words(const std::vector<std::string>& words, DriverOptions& opt, std::string& err) {
  for (size_t i = 0; i < words.size(); ++i) {
    std::string k = words[i], v;
    size_t eq = k.find('=');
    if (eq != std::string::npos) {
      v = k.substr(eq + 1);
      k = k.substr(0, eq);
    } else {
      if (i + 1 >= words.size()) {
        err = "option '" + k + "' needs a value (key=value)";
        return false;
      }
      v = words[++i];
    }
    v = unquote(v);
    if (k.empty()) {
      err = "empty option name in '" + words[i] + "'";
      return false;
    }
    if (k == "wantsol") {
      long w;
      if (!to_int(v, w) || w < 0 || w > 15) {
        err = "wantsol must be an integer 0..15, got '" + v + "'";
        return false;
      }
      opt.wantsol = static_cast<int>(w);
      opt.wantsol_set = true;
    } else if (k == "max_wall_time") {
      double d;
      if (!to_double(v, d) || !(d > 0)) {
        err = "max_wall_time must be a positive number of seconds, got '" + v + "'";
        return false;
      }
      opt.max_wall_time = d;
    } else if (k == "objno") {
      long w;
      if (!to_int(v, w) || w < 0) {
        err = "objno must be a non-negative integer, got '" + v + "'";
        return false;
      }
      opt.objno = static_cast<int>(w);
    } else if (k == "linear_solver") {
      // ldlt: the driver's own factorization, handed to Ipopt as its MA27 (see ma27_abi.hpp);
      // the last linear_solver word decides, as for every other option
      opt.ldlt = v == "ldlt";
      opt.spral = v == "spral";
      opt.ipopt.push_back({k, opt.ldlt || opt.spral ? "ma27" : v});
    } else if (k == "spral_ordering") {
      if (v != "amd" && v != "metis" && v != "matching") {
        err = "spral_ordering must be amd, metis or matching, got '" + v + "'";
        return false;
      }
      opt.spral_ordering = v;
    } else if (k == "spral_threads") {
      long t;
      if (!to_int(v, t) || t < 1 || t > 1024) {
        err = "spral_threads must be a positive integer, got '" + v + "'";
        return false;
      }
      opt.spral_threads = static_cast<int>(t);
    } else if (k == "spral_library") {
      opt.spral_library = v;
    } else if (k == "ldlt_ordering") {
      if (v == "amd") {
        opt.ldlt_ordering = SparseLDLT::Ordering::amd;
      } else if (v == "metis") {
        opt.ldlt_ordering = SparseLDLT::Ordering::metis;
      } else if (v == "auto") {
        opt.ldlt_ordering = SparseLDLT::Ordering::automatic;
      } else {
        err = "ldlt_ordering must be amd, metis or auto, got '" + v + "'";
        return false;
      }
    } else if (k == "ldlt_kernel") {
      if (v == "auto") {
        opt.ldlt_kernel = SparseLDLT::Kernel::automatic;
      } else if (v == "simplicial") {
        opt.ldlt_kernel = SparseLDLT::Kernel::simplicial;
      } else if (v == "supernodal") {
        opt.ldlt_kernel = SparseLDLT::Kernel::supernodal;
      } else {
        err = "ldlt_kernel must be auto, simplicial or supernodal, got '" + v + "'";
        return false;
      }
    } else if (k == "ldlt_threads") {
      if (v != "1" && v != "2") {
        err = "ldlt_threads must be 1 or 2, got '" + v + "'";
        return false;
      }
      opt.ldlt_threads = v == "2" ? 2 : 1;
    } else if (k == "kkt_dump") {
      const size_t slash = v.rfind('/');
      const std::string folder = slash == std::string::npos ? "." : v.substr(0, std::max<size_t>(slash, 1));
      struct stat info;
      if (v.empty() || v.back() == '/' || stat(folder.c_str(), &info) != 0 || !S_ISDIR(info.st_mode)) {
        err = "kkt_dump needs a file prefix in an existing folder, got '" + v + "'";
        return false;
      }
      opt.kkt_dump = v;
    } else if (k == "kkt_dump_at") {
      opt.kkt_dump_at.clear();
      std::stringstream list(v);
      std::string item;
      long at;
      while (std::getline(list, item, ','))
        if (to_int(item, at) && at >= 1) {
          opt.kkt_dump_at.push_back(at);
        } else {
          err = "kkt_dump_at must list factorization numbers >= 1, separated by commas, got '" + v + "'";
          return false;
        }
      if (opt.kkt_dump_at.empty()) {
        err = "kkt_dump_at must list factorization numbers >= 1, separated by commas, got '" + v + "'";
        return false;
      }
    } else if (k == "outlev") {
      opt.ipopt.push_back({"print_level", v});
    } else if (k == "maxit") {
      opt.ipopt.push_back({"max_iter", v});
    } else if (k == "halt_on_ampl_error") {
      // ASL's reading in Ipopt's own driver: yes or no
      if (v != "yes" && v != "no") {
        err = "halt_on_ampl_error must be yes or no, got '" + v + "'";
        return false;
      }
      opt.halt_on_error = v == "yes";
    } else {
      opt.ipopt.push_back({k, v});
    }
  }
  if (!opt.kkt_dump.empty() && !opt.ldlt && !opt.spral) {
    err = "kkt_dump needs linear_solver=ldlt or spral: the matrices are taken where these receive them";
    return false;
  }
  // MC19 scaling belongs to HSL and is not there with ldlt or spral; an explicit choice still wins
  if (opt.ldlt || opt.spral) opt.ipopt.insert(opt.ipopt.begin(), {"linear_system_scaling", "none"});
  // MUMPS' automatic choice (7) takes SCOTCH on many files, whose fill differs from run to run;
  // AMF gives every run of a file the same factors (Debian's MUMPS has no METIS)
  const bool pivot_order_given = std::any_of(opt.ipopt.begin(), opt.ipopt.end(),
                                             [](const auto& kv) { return kv.first == "mumps_pivot_order"; });
  if (!opt.ldlt && !opt.spral && !pivot_order_given) opt.ipopt.insert(opt.ipopt.begin(), {"mumps_pivot_order", "2"});
  return true;
}

void list_options(Ipopt::IpoptApplication& app, std::FILE* out) {
  const char* own[][2] = {
      {"wantsol", "write .sol (1), print primals (2), duals (4), no solution message (8); AMPL's bits"},
      {"max_wall_time", "wall-clock limit in seconds from the start of the process, in every phase"},
      {"objno", "objective to use, 1-based; 0 = none (feasibility)"},
      {"outlev", "synonym of print_level"},
      {"maxit", "synonym of max_iter"},
      {"halt_on_ampl_error", "yes: an evaluation error ends the run with a message (exit 1, no .sol)"},
      {"linear_solver", "Ipopt's linear_solver, plus ldlt (the driver's sparse LDL^T) and spral (SPRAL SSIDS)"},
      {"ldlt_ordering", "fill-reducing order for ldlt: amd, metis or auto"},
      {"ldlt_kernel", "numeric kernel of ldlt: auto, simplicial or supernodal"},
      {"ldlt_threads", "threads of ldlt's supernodal kernel: 1 (default) or 2"},
      {"spral_ordering", "fill-reducing order for spral: amd, metis or matching"},
      {"spral_threads", "OpenMP threads of spral (default 1)"},
      {"spral_library", "path of libspral.so (default: $SPRAL_LIBRARY, else solver_bin/lib/libspral.so)"},
      {"kkt_dump", "with ldlt or spral: write KKT matrices to PREFIX-K.kkt (K: the factorization number)"},
      {"kkt_dump_at", "factorizations kkt_dump writes, comma-separated (default 1)"},
  };
  for (const auto& kv : own) std::fprintf(out, "%-36s %s\n", kv[0], kv[1]);
  for (const auto& kv : app.RegOptions()->RegisteredOptionsList()) {
    if (kv.first == "linear_solver") continue;
    std::fprintf(out, "%-36s %s\n", kv.first.c_str(), kv.second->ShortDescription().c_str());
  }
}

namespace {
// "valid values: a, b, c" or "valid range: ...", for the one-line report of a value out of range.
std::string valid_settings(const Ipopt::RegisteredOption& ro, bool with_ldlt) {
  std::ostringstream os;
  if (ro.Type() == Ipopt::OT_String) {
    os << "valid values:";
    const char* sep = " ";
    for (const auto& e : ro.GetValidStrings()) {
      if (e.value_ == "*") continue;
      os << sep << e.value_;
      sep = ", ";
    }
    if (with_ldlt) os << sep << "ldlt (the driver's sparse LDL^T), spral (SPRAL SSIDS)";
    return os.str();
  }
  const bool number = ro.Type() == Ipopt::OT_Number;
  os << "valid range: ";
  if (ro.HasLower()) {
    if (number) os << ro.LowerNumber() << (ro.LowerStrict() ? " < " : " <= ");
    else os << ro.LowerInteger() << " <= ";
  }
  os << "value";
  if (ro.HasUpper()) {
    if (number) os << (ro.UpperStrict() ? " < " : " <= ") << ro.UpperNumber();
    else os << " <= " << ro.UpperInteger();
  }
  return os.str();
}
}  // namespace

bool apply_ipopt_options(Ipopt::IpoptApplication& app, const DriverOptions& opt, std::string& err) {
  using namespace Ipopt;
  SmartPtr<RegisteredOptions> reg = app.RegOptions();
  SmartPtr<OptionsList> ol = app.Options();
  for (const auto& kv : opt.ipopt) {
    SmartPtr<const RegisteredOption> ro = reg->GetOption(kv.first);
    if (!IsValid(ro)) {
      err = "unknown option '" + kv.first + "'";
      return false;
    }
    // the range is checked here, before Ipopt would print its documentation of the option
    bool ok = false, in_range = true;
    switch (ro->Type()) {
      case OT_Number: {
        double d;
        ok = to_double(kv.second, d) && (in_range = ro->IsValidNumberSetting(d)) && ol->SetNumericValue(kv.first, d);
        break;
      }
      case OT_Integer: {
        long w;
        ok = to_int(kv.second, w) && (in_range = ro->IsValidIntegerSetting(static_cast<Index>(w))) &&
             ol->SetIntegerValue(kv.first, static_cast<Index>(w));
        break;
      }
      case OT_String:
        ok = (in_range = ro->IsValidStringSetting(kv.second)) && ol->SetStringValue(kv.first, kv.second);
        break;
      default:
        ok = false;
    }
    if (!ok) {
      err = "invalid value '" + kv.second + "' for option '" + kv.first + "'";
      if (!in_range) err += "; " + valid_settings(*ro, kv.first == "linear_solver");
      return false;
    }
  }
  return true;
}

}  // namespace nlsolve
