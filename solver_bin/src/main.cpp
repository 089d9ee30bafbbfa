// main.cpp - the AMPL-interfaced Ipopt driver:  ipopt stub[.nl] [-AMPL] [key=value ...]
//
// Developer flags (not AMPL conventions, used by the tests and the benchmark):
//   --eval-only     print {"n","m","f","g"} at the file's starting point as JSON and exit
//   --stats=FILE    after the solve, write timings (read, set-up, evaluations, iterations) as JSON
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "IpIpoptApplication.hpp"
#include "IpoptConfig.h"
#include "expr.hpp"
#include "ma27_abi.hpp"
#include "nl_reader.hpp"
#include "options.hpp"
#include "sol_writer.hpp"
#include "tnlp.hpp"

using namespace nlsolve;

namespace {

const char* kDriver = "modelgen AMPL driver 0.1";

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool file_exists(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return static_cast<bool>(f);
}

void json_num(std::ostream& os, double v) {
  if (std::isfinite(v)) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    os << b;
  } else {
    os << "null";
  }
}

// solve_result_num and message for an Ipopt return status (codes of Ipopt's own AMPL driver).
int result_code(const SolveResult& r, std::string& msg) {
  using namespace Ipopt;
  if (r.wall_time_hit) {
    msg = "Maximum wall time exceeded.";
    return 402;
  }
  switch (r.status) {
    case SUCCESS: msg = "Optimal Solution Found"; return 0;
    case STOP_AT_ACCEPTABLE_POINT: msg = "Solved To Acceptable Level."; return 1;
    case FEASIBLE_POINT_FOUND: msg = "Found feasible point for square problem."; return 2;
    case LOCAL_INFEASIBILITY: msg = "Converged to a locally infeasible point. Problem may be infeasible."; return 200;
    case DIVERGING_ITERATES: msg = "Iterates diverging; problem might be unbounded."; return 300;
    case MAXITER_EXCEEDED: msg = "Maximum Number of Iterations Exceeded."; return 400;
    case CPUTIME_EXCEEDED: msg = "Maximum CPU Time Exceeded."; return 401;
    case USER_REQUESTED_STOP: msg = "Stopped by the user."; return 403;
    case STOP_AT_TINY_STEP: msg = "Search Direction becomes Too Small."; return 500;
    case RESTORATION_FAILURE: msg = "Restoration Phase Failed."; return 501;
    case ERROR_IN_STEP_COMPUTATION: msg = "Error in step computation (regularization becomes too large?)!"; return 502;
    case TOO_FEW_DEGREES_OF_FREEDOM: msg = "Problem has too few degrees of freedom."; return 503;
    case INVALID_NUMBER_DETECTED: msg = "Invalid number in NLP function or derivative detected."; return 504;
    case INVALID_OPTION: msg = "Invalid option."; return 505;
    case OUT_OF_MEMORY: msg = "Not enough memory."; return 506;
    default: msg = "Unknown Error"; return 507;
  }
}

int result_code_app(Ipopt::ApplicationReturnStatus s, std::string& msg) {
  using namespace Ipopt;
  switch (s) {
    case Not_Enough_Degrees_Of_Freedom: msg = "Problem has too few degrees of freedom."; return 503;
    case Invalid_Problem_Definition: msg = "Invalid problem definition."; return 508;
    case Invalid_Option: msg = "Invalid option."; return 505;
    case Invalid_Number_Detected: msg = "Invalid number in NLP function or derivative detected."; return 504;
    case Insufficient_Memory: msg = "Not enough memory."; return 506;
    default: msg = "Ipopt failed without a solution (status " + std::to_string(static_cast<int>(s)) + ")."; return 509;
  }
}

void usage() {
  std::fprintf(stderr,
               "usage: ipopt stub[.nl] [-AMPL] [-o file.sol] [key=value ...]\n"
               "       ipopt -v\n"
               "Options also come from the ipopt_options environment variable and ipopt.opt.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string stub, solpath;
  bool ampl = false, eval_only = false;
  std::string stats_path;
  std::vector<std::string> words;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-v" || a == "--version") {
      std::printf("Ipopt %s (%s, Debian libipopt, MUMPS)\n", IPOPT_VERSION, kDriver);
      return 0;
    } else if (a == "-AMPL") {
      ampl = true;
    } else if (a == "-o") {
      if (i + 1 >= argc) { usage(); return 1; }
      solpath = argv[++i];
    } else if (a == "--eval-only") {
      eval_only = true;
    } else if (a.rfind("--stats=", 0) == 0) {
      stats_path = a.substr(8);
    } else if (a == "-s" || a == "-e" || a == "-=") {
      // AMPL's other standard flags; accepted and ignored
    } else if (stub.empty() && !a.empty() && a[0] != '-' && a.find('=') == std::string::npos) {
      stub = a;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "ipopt: unknown flag '%s'\n", a.c_str());
      usage();
      return 1;
    } else {
      words.push_back(a);
    }
  }
  if (stub.empty()) {
    usage();
    return 1;
  }
  // stub or stub.nl
  std::string nlpath = stub;
  if (!(nlpath.size() > 3 && nlpath.compare(nlpath.size() - 3, 3, ".nl") == 0 && file_exists(nlpath))) {
    if (file_exists(stub + ".nl")) nlpath = stub + ".nl";
    else if (!file_exists(stub)) {
      std::fprintf(stderr, "ipopt: %s: cannot open file (nor %s.nl): %s\n", stub.c_str(), stub.c_str(),
                   std::strerror(errno ? errno : ENOENT));
      return 2;
    }
  }
  std::string base = nlpath;
  if (base.size() > 3 && base.compare(base.size() - 3, 3, ".nl") == 0) base.resize(base.size() - 3);
  if (solpath.empty()) solpath = base + ".sol";

  // Options: environment first, then the command line (later words win).
  DriverOptions opt;
  std::string err;
  {
    std::vector<std::string> all;
    if (const char* env = std::getenv("ipopt_options")) all = split_words(env);
    all.insert(all.end(), words.begin(), words.end());
    if (!parse_option_words(all, opt, err)) {
      std::fprintf(stderr, "ipopt: %s\n", err.c_str());
      return 1;
    }
  }

  double t0 = now();
  Problem P;
  try {
    P = read_nl_file(nlpath);
  } catch (const NlError& e) {
    std::fprintf(stderr, "ipopt: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "ipopt: %s: out of memory while reading\n", nlpath.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ipopt: %s: %s\n", nlpath.c_str(), e.what());
    return 2;
  }
  double t_read = now() - t0;

  int objno = opt.objno - 1;   // 0-based, -1 = none
  if (P.nobj == 0) objno = -1;
  if (objno >= P.nobj) {
    std::fprintf(stderr, "ipopt: objno=%d but %s has %d objectives\n", opt.objno, nlpath.c_str(), P.nobj);
    return 1;
  }
  t0 = now();
  Evaluator ev(P, objno);
  double t_setup = now() - t0;

  if (eval_only) {
    ev.set_x(P.x0.data());
    std::vector<double> g(P.m);
    ev.con_values(g.data());
    std::ostringstream os;
    os << "{\"n\": " << P.n << ", \"m\": " << P.m << ", \"nobj\": " << P.nobj << ", \"f\": ";
    if (objno >= 0) json_num(os, ev.obj_value());
    else os << "null";
    os << ", \"g\": [";
    for (int i = 0; i < P.m; ++i) {
      if (i) os << ", ";
      json_num(os, g[i]);
    }
    os << "], \"nnz_jac\": " << ev.jac_row().size() << ", \"nnz_hess\": " << ev.hess_row().size()
       << ", \"t_read\": " << t_read << ", \"t_setup\": " << t_setup << "}";
    std::printf("%s\n", os.str().c_str());
    return 0;
  }

  const double sign = (objno >= 0 && P.obj_sense[objno] == 1) ? -1.0 : 1.0;
  SolveResult res;
  EvalStats st;
  std::string msg;
  int code = 0;
  double t_solve = 0;

  // Bounds that cannot be met are reported as infeasible without calling Ipopt.
  std::string bad;
  for (int j = 0; j < P.n && bad.empty(); ++j)
    if (P.xl[j] > P.xu[j]) bad = "variable " + std::to_string(j) + " has lower bound > upper bound";
  for (int i = 0; i < P.m && bad.empty(); ++i)
    if (P.gl[i] > P.gu[i]) bad = "constraint " + std::to_string(i) + " has lower bound > upper bound";
  if (!bad.empty()) {
    msg = "Infeasible bounds: " + bad + ".";
    code = 200;
    res.x = P.x0;
    res.lambda.assign(P.m, 0.0);
  } else if (P.n == 0) {
    ev.set_x(nullptr);
    std::vector<double> g(P.m);
    ev.con_values(g.data());
    bool feas = true;
    for (int i = 0; i < P.m; ++i) feas = feas && g[i] >= P.gl[i] - 1e-9 && g[i] <= P.gu[i] + 1e-9;
    msg = feas ? "Optimal Solution Found (no variables)" : "Infeasible (no variables)";
    code = feas ? 0 : 200;
    res.lambda.assign(P.m, 0.0);
    res.obj = ev.obj_value();
  } else {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    if (opt.ldlt) {
      register_ldlt_as_ma27();
      if (!(opt.wantsol & 8)) std::printf("linear solver: ldlt (the driver's sparse LDL^T, run through Ipopt's MA27 interface)\n");
    }
    // Option file: option_file_name if given, else ipopt.opt (read last, so it wins).
    std::string optfile = "ipopt.opt";
    DriverOptions passed = opt;
    passed.ipopt.clear();
    for (auto& kv : opt.ipopt) {
      if (kv.first == "option_file_name") optfile = kv.second;
      else passed.ipopt.push_back(kv);
    }
    if (!apply_ipopt_options(*app, passed, err)) {
      std::fprintf(stderr, "ipopt: %s\n", err.c_str());
      return 1;
    }
    Ipopt::ApplicationReturnStatus st0 = app->Initialize(optfile);
    if (st0 != Ipopt::Solve_Succeeded) {
      std::fprintf(stderr, "ipopt: error in the options (file %s or arguments)\n", optfile.c_str());
      return 1;
    }
    Ipopt::SmartPtr<Ipopt::TNLP> tnlp = new NlTNLP(P, ev, sign, opt.max_wall_time, st, res);
    double ts = now();
    Ipopt::ApplicationReturnStatus rs;
    try {
      rs = app->OptimizeTNLP(tnlp);
    } catch (std::exception& e) {
      std::fprintf(stderr, "ipopt: exception: %s\n", e.what());
      rs = Ipopt::Unrecoverable_Exception;
    } catch (...) {
      rs = Ipopt::Unrecoverable_Exception;
    }
    t_solve = now() - ts;
    if (res.finalized) {
      code = result_code(res, msg);
    } else {
      code = result_code_app(rs, msg);
      res.x = P.x0;
      res.lambda.assign(P.m, 0.0);
    }
  }

  // .sol
  SolData sd;
  sd.message = std::string("Ipopt ") + IPOPT_VERSION + " (" + kDriver + "): " + msg;
  sd.options = P.ampl_options;
  sd.has_vbtol = P.has_vbtol;
  sd.vbtol = P.vbtol;
  sd.ncon = P.m;
  sd.nvar = P.n;
  sd.duals.resize(P.m);
  for (int i = 0; i < P.m; ++i) sd.duals[i] = -sign * res.lambda[i];   // AMPL sign convention
  sd.primals = res.x;
  sd.objno = objno >= 0 ? objno : 0;   // 0-based objective index, as ASL writes it
  sd.solve_result_num = code;
  bool ok = P.binary ? write_sol_binary(solpath, sd) : write_sol_text(solpath, sd);
  if (!ok) {
    std::fprintf(stderr, "ipopt: cannot write %s: %s\n", solpath.c_str(), std::strerror(errno));
    return 1;
  }

  if (!(opt.wantsol & 8)) {
    std::printf("\n%s\n", sd.message.c_str());
    if (!ampl) {
      std::printf("solve_result_num %d, objective %.17g, %d iterations, wrote %s\n", code, res.obj,
                  st.iterations, solpath.c_str());
    }
  }
  if (opt.wantsol & 2)
    for (int j = 0; j < P.n; ++j) std::printf("x[%d] = %.17g\n", j, sd.primals[j]);
  if (opt.wantsol & 4)
    for (int i = 0; i < P.m; ++i) std::printf("dual[%d] = %.17g\n", i, sd.duals[i]);
  std::fflush(stdout);

  if (!stats_path.empty()) {
    std::ofstream os(stats_path);
    os << "{\"t_read\": " << t_read << ", \"t_setup\": " << t_setup << ", \"t_solve\": " << t_solve
       << ", \"iterations\": " << st.iterations << ", \"t_eval\": " << st.total()
       << ", \"t_f\": " << st.t_f << ", \"t_g\": " << st.t_g << ", \"t_grad\": " << st.t_grad
       << ", \"t_jac\": " << st.t_jac << ", \"t_hess\": " << st.t_hess << ", \"n_f\": " << st.n_f
       << ", \"n_g\": " << st.n_g << ", \"n_grad\": " << st.n_grad << ", \"n_jac\": " << st.n_jac
       << ", \"n_hess\": " << st.n_hess << ", \"nnz_jac\": " << ev.jac_row().size()
       << ", \"nnz_hess\": " << ev.hess_row().size() << ", \"tape_nodes\": " << ev.tape_nodes()
       << ", \"terms\": " << ev.n_terms() << ", \"solve_result_num\": " << code << ", \"objective\": ";
    json_num(os, res.obj);
    os << "}\n";
  }
  return 0;
}
