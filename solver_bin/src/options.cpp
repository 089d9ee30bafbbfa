// options.cpp - option words and their hand-over to Ipopt.
#include "options.hpp"

#include <cerrno>
#include <cstdlib>

namespace nlsolve {

std::vector<std::string> split_words(const std::string& s) {
  std::vector<std::string> w;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\n' || s[i] == '\r')) ++i;
    if (i >= s.size()) break;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\n' && s[j] != '\r') ++j;
    w.push_back(s.substr(i, j - i));
    i = j;
  }
  return w;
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
      opt.ipopt.push_back({k, opt.ldlt ? "ma27" : v});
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
    } else if (k == "outlev") {
      opt.ipopt.push_back({"print_level", v});
    } else {
      opt.ipopt.push_back({k, v});
    }
  }
  // MC19 scaling belongs to HSL and is not there with ldlt; an explicit choice still wins
  if (opt.ldlt) opt.ipopt.insert(opt.ipopt.begin(), {"linear_system_scaling", "none"});
  return true;
}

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
    bool ok = false;
    switch (ro->Type()) {
      case OT_Number: {
        double d;
        ok = to_double(kv.second, d) && ol->SetNumericValue(kv.first, d);
        break;
      }
      case OT_Integer: {
        long w;
        ok = to_int(kv.second, w) && ol->SetIntegerValue(kv.first, static_cast<Index>(w));
        break;
      }
      case OT_String:
        ok = ol->SetStringValue(kv.first, kv.second);
        break;
      default:
        ok = false;
    }
    if (!ok) {
      err = "invalid value '" + kv.second + "' for option '" + kv.first + "'";
      return false;
    }
  }
  return true;
}

}  // namespace nlsolve
