// main.cpp - the AMPL-interfaced Ipopt driver:  ipopt stub[.nl] [-AMPL] [key=value ...]
//
// Developer flags (not AMPL conventions, used by the tests and the benchmark):
//   --eval-only     print {"n","m","f","g"} at the file's starting point as JSON and exit
//   --stats=FILE    after the solve, write timings (read, set-up, evaluations, iterations) as JSON
//   --die-with-parent=PID   the kernel kills the driver when the process PID that started it ends
//                   (modelgen's runner: the same guarantee as a pre-exec hook, without the slow fork)
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <pthread.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "IpIpoptApplication.hpp"
#include "IpoptConfig.h"
#include "blas_threads.hpp"
#include "console.hpp"
#include "expr.hpp"
#include "ma27_abi.hpp"
#include "nl_reader.hpp"
#include "options.hpp"
#include "sol_writer.hpp"
#include "spral_abi.hpp"
#include "tnlp.hpp"
#include "watchdog.hpp"

using namespace nlsolve;

namespace {

const char* kDriver = "modelgen AMPL driver 0.1";

// Seconds the watchdog lets the main thread stop by itself before it writes the .sol.
const double kStopGrace = 1.0;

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
int result_code(Ipopt::SolverReturn status, std::string& msg) {
  using namespace Ipopt;
  switch (status) {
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

// solve_result_num and message for a run stopped by max_wall_time or a signal.
int stop_code(const StopState& stop, std::string& msg) {
  if (stop.reason() == StopReason::wall_time) {
    msg = "Maximum wall time exceeded.";
    return 402;
  }
  int s = stop.signal_number();
  msg = s == SIGINT ? "Stopped by the user (SIGINT)." : s == SIGTERM ? "Stopped by the user (SIGTERM)." : "Stopped by the user.";
  return 403;
}

// solve_result_num and message once Ipopt has returned.
int solve_code(const SolveResult& res, Ipopt::ApplicationReturnStatus rs, const StopState& stop,
               std::string& msg) {
  if (res.stopped != StopReason::none) return stop_code(stop, msg);
  if (res.finalized) return result_code(res.status, msg);
  return result_code_app(rs, msg);
}

std::string sol_message(const std::string& msg) {
  return std::string("Ipopt ") + IPOPT_VERSION + " (" + kDriver + "): " + msg;
}

bool write_sol_file(const std::string& path, bool binary, const SolData& sd) {
  return binary ? write_sol_binary(path, sd) : write_sol_text(path, sd);
}

// ipopt_zL_out and ipopt_zU_out in AMPL's signs (see ampl_zL, ampl_zU).
std::vector<Suffix> bound_multiplier_suffixes(const SolveResult& res, double sign) {
  std::vector<double> zl(res.z_L.size()), zu(res.z_U.size());
  for (size_t j = 0; j < zl.size(); ++j) zl[j] = ampl_zL(res.z_L[j], sign);
  for (size_t j = 0; j < zu.size(); ++j) zu[j] = ampl_zU(res.z_U[j], sign);
  return {real_suffix("ipopt_zL_out", SUFFIX_VAR, zl), real_suffix("ipopt_zU_out", SUFFIX_VAR, zu)};
}

void print_normally(const std::string& text) {
  std::fputs(text.c_str(), stdout);
  std::fflush(stdout);
}

// For the watchdog: the main thread may hold stdout's lock (stuck inside a line of Ipopt's log),
// so text goes after the buffered output only when the lock is free, else straight to the fd.
void print_without_waiting(const std::string& text) {
  if (ftrylockfile(stdout) == 0) {
    print_normally(text);
    funlockfile(stdout);
  } else {
    ssize_t r = write(STDOUT_FILENO, text.data(), text.size());
    (void)r;
  }
}

// The .sol of a run stopped before Ipopt reported a point: the last point with the stop's code.
// Returns the exit status.
int write_stopped_sol(const LastPoint& last, const StopState& stop, const std::string& solpath,
                      int wantsol, void (*print)(const std::string&)) {
  bool binary = false;
  SolData sd = last.snapshot(binary);
  std::string msg;
  sd.solve_result_num = stop_code(stop, msg);
  sd.message = sol_message(msg);
  if (!write_sol_file(solpath, binary, sd)) {
    std::string e = "ipopt: cannot write " + solpath + ": " + std::strerror(errno) + "\n";
    ssize_t r = write(STDERR_FILENO, e.data(), e.size());
    (void)r;
    return 1;
  }
  if (!(wantsol & 8)) print("\n" + sd.message + "\n");
  return 0;
}

// Makes the main thread the only writer of the .sol; if the watchdog already is, this waits
// for it to end the process.
void claim_sol(StopState& stop, Watchdog& watchdog) {
  if (!stop.claim_sol()) watchdog.finish();
}

// --eval-only: sizes, f and g at the file's starting point (x segment, zeros elsewhere) as JSON.
void print_eval_at_x0(const Problem& P, Evaluator& ev, int objno, double t_read, double t_setup) {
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
}

// --stats=FILE: the timings and counts of the run as JSON.
void write_stats(const std::string& path, double t_read, double t_setup, double t_solve,
                 const EvalStats& st, const Evaluator& ev, int code, double objective) {
  std::ofstream os(path);
  os << "{\"t_read\": " << t_read << ", \"t_setup\": " << t_setup << ", \"t_solve\": " << t_solve
     << ", \"iterations\": " << st.iterations << ", \"t_eval\": " << st.total()
     << ", \"t_f\": " << st.t_f << ", \"t_g\": " << st.t_g << ", \"t_grad\": " << st.t_grad
     << ", \"t_jac\": " << st.t_jac << ", \"t_hess\": " << st.t_hess << ", \"n_f\": " << st.n_f
     << ", \"n_g\": " << st.n_g << ", \"n_grad\": " << st.n_grad << ", \"n_jac\": " << st.n_jac
     << ", \"n_hess\": " << st.n_hess << ", \"nnz_jac\": " << ev.jac_row().size()
     << ", \"nnz_hess\": " << ev.hess_row().size() << ", \"tape_nodes\": " << ev.tape_nodes()
     << ", \"terms\": " << ev.n_terms() << ", \"product_terms\": " << ev.n_product_terms()
     << ", \"solve_result_num\": " << code << ", \"objective\": ";
  json_num(os, objective);
  const FactorStats sp = spral_stats();
  if (sp.factorizations > 0)
    os << ", \"spral_factorizations\": " << sp.factorizations << ", \"spral_singular\": " << sp.singular
       << ", \"spral_solves\": " << sp.solves << ", \"spral_factor_s\": " << sp.factor_seconds
       << ", \"spral_order_s\": " << sp.order_seconds << ", \"spral_solve_s\": " << sp.solve_seconds
       << ", \"spral_factor_entries\": " << sp.factor_entries << ", \"spral_factor_flops\": " << sp.factor_flops
       << ", \"spral_total_flops\": " << sp.total_flops << ", \"spral_ordering\": \"" << sp.ordering << "\"";
  LdltStats ls = ldlt_stats();
  if (ls.factorizations > 0)
    os << ", \"ldlt_factorizations\": " << ls.factorizations << ", \"ldlt_singular\": " << ls.singular
       << ", \"ldlt_orders\": " << ls.orders << ", \"ldlt_solves\": " << ls.solves
       << ", \"ldlt_factor_s\": " << ls.factor_seconds << ", \"ldlt_order_s\": " << ls.order_seconds
       << ", \"ldlt_solve_s\": " << ls.solve_seconds
       << ", \"ldlt_factor_entries\": " << ls.factor_entries << ", \"ldlt_factor_flops\": " << ls.factor_flops
       << ", \"ldlt_total_flops\": " << ls.total_flops << ", \"ldlt_ordering\": \"" << ls.ordering << "\""
       << ", \"ldlt_kernel\": \"" << ls.kernel << "\", \"ldlt_threads\": " << ls.threads;
  os << "}\n";
}

// Ipopt with the driver's options and the option file on the problem; fills res, st and rs.
// Returns false, with a message on stderr, when the options are rejected.
bool run_ipopt(const Problem& P, Evaluator& ev, double sign, const DriverOptions& opt, StopState& stop,
               LastPoint& last, EvalStats& st, SolveResult& res, Ipopt::ApplicationReturnStatus& rs) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = make_application(opt.ldlt ? "ldlt" : opt.spral ? "spral" : "");
  const KktDumpSetup dump{opt.kkt_dump, opt.kkt_dump_at, P.m};
  if (opt.ldlt) {
    LdltSetup setup;
    setup.ordering = opt.ldlt_ordering;
    setup.kernel = opt.ldlt_kernel;
    setup.threads = opt.ldlt_threads;
    if (setup.threads > 1 && !thread_safe_blas()) {
      std::cerr << "ipopt: ldlt_threads=2 needs a BLAS that two threads may call at once: the system's is "
                   "OpenBLAS's serial build and libopenblas0-pthread is not installed; ldlt runs on one thread\n";
      setup.threads = 1;
    }
    setup.dump = dump;
    register_ldlt_as_ma27(setup);
  }
  if (opt.spral) {
    SpralSetup setup;
    setup.library = opt.spral_library.empty() ? default_spral_library() : opt.spral_library;
    setup.ordering = opt.spral_ordering;
    setup.threads = opt.spral_threads;
    setup.dump = dump;
    std::string err;
    if (!register_spral_as_ma27(setup, err)) {
      std::fprintf(stderr, "ipopt: linear_solver=spral: %s (spral_library=PATH names it; bash setup.sh links the "
                           "cmeel-spral wheel's to solver_bin/lib/)\n", err.c_str());
      return false;
    }
  }
  // Option file: option_file_name if given, else ipopt.opt (read last, so it wins).
  std::string optfile = "ipopt.opt";
  DriverOptions passed = opt;
  passed.ipopt.clear();
  for (auto& kv : opt.ipopt) {
    if (kv.first == "option_file_name") optfile = kv.second;
    else passed.ipopt.push_back(kv);
  }
  std::string err;
  if (!apply_ipopt_options(*app, passed, err)) {
    std::fprintf(stderr, "ipopt: %s\n", err.c_str());
    return false;
  }
  if (app->Initialize(optfile) != Ipopt::Solve_Succeeded) {
    std::fprintf(stderr, "ipopt: error in the options (file %s or arguments)\n", optfile.c_str());
    return false;
  }
  Ipopt::SmartPtr<NlTNLP> nl_tnlp = new NlTNLP(P, ev, sign, stop, last, st, res);
  nl_tnlp->halt_on_evaluation_error(opt.halt_on_error);
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp = GetRawPtr(nl_tnlp);
  try {
    rs = app->OptimizeTNLP(tnlp);
  } catch (std::exception& e) {
    std::fprintf(stderr, "ipopt: exception: %s\n", e.what());
    rs = Ipopt::Unrecoverable_Exception;
  } catch (...) {
    rs = Ipopt::Unrecoverable_Exception;
  }
  return true;
}

// print_level=0 among the options given: Ipopt prints nothing, and neither does the driver's summary.
bool silenced(const DriverOptions& opt) {
  bool silent = false;
  for (const auto& kv : opt.ipopt)
    if (kv.first == "print_level") silent = kv.second == "0";
  return silent;
}

void usage() {
  std::fprintf(stderr,
               "usage: ipopt stub[.nl] [-AMPL] [-o file.sol] [key=value ...]\n"
               "       ipopt -v        (version)\n"
               "       ipopt -=        (list the options)\n"
               "Options also come from the ipopt_options environment variable and ipopt.opt.\n");
}

}  // namespace

int main(int argc, char** argv) {
  const double t_start = steady_seconds();   // max_wall_time counts from the start of the process
  // A stop reaches the driver even when the process that started it blocks SIGINT and SIGTERM (a
  // sweep's worker holds Ctrl-C off); the watchdog's handlers replace an inherited SIG_IGN.
  sigset_t stops;
  sigemptyset(&stops);
  sigaddset(&stops, SIGINT);
  sigaddset(&stops, SIGTERM);
  pthread_sigmask(SIG_UNBLOCK, &stops, nullptr);
  std::string stub, solpath;
  bool ampl = false, eval_only = false;
  std::string stats_path;
  std::vector<std::string> words;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-v" || a == "--version") {
      std::printf("Ipopt %s (%s; Debian libipopt; linear solvers: mumps, the default, ldlt, the "
                  "driver's sparse LDL^T on SuiteSparse LDL, and spral, SPRAL SSIDS when its library is there)\n",
                  IPOPT_VERSION, kDriver);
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
    } else if (a.rfind("--die-with-parent=", 0) == 0) {
      char* end = nullptr;
      const long parent = std::strtol(a.c_str() + 18, &end, 10);
      if (end == a.c_str() + 18 || *end != '\0' || parent <= 0) {
        std::fprintf(stderr, "ipopt: --die-with-parent needs a process id, not '%s'\n", a.c_str() + 18);
        return 1;
      }
      // Asked after the exec, so the parent may be gone already: then we were adopted, and stop.
      if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || getppid() != static_cast<pid_t>(parent)) {
        std::fprintf(stderr, "ipopt: parent process %ld is gone; not solving\n", parent);
        return 1;
      }
    } else if (a == "-=") {
      Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
      list_options(*app, stdout);
      return 0;
    } else if (a == "-s" || a == "-e") {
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

  // Signals and max_wall_time are watched from here on (not with --eval-only, which writes no .sol).
  const int objno = opt.objno - 1;   // 0-based, -1 = none
  StopState stop;
  LastPoint last;
  std::unique_ptr<Watchdog> watchdog;
  if (!eval_only) {
    const double deadline = opt.max_wall_time > 0 ? t_start + opt.max_wall_time : 0.0;
    const int wantsol = opt.wantsol;
    watchdog.reset(new Watchdog(stop, deadline, kStopGrace, [&last, &stop, solpath, wantsol] {
      return write_stopped_sol(last, stop, solpath, wantsol, print_without_waiting);
    }));
  }

  double t0 = steady_seconds();
  Problem P;
  try {
    P = read_nl_file(nlpath, [&last, objno](const Problem& header) {
      last.set_problem(header, header.nobj > 0 ? objno : -1);
    });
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
  double t_read = steady_seconds() - t0;
  // Ipopt solves the continuous relaxation, as Ipopt's own AMPL driver does, and says so once.
  if (P.nbinary + P.ninteger > 0)
    std::printf("==> Warning: Treating %d binary and %d integer variables as continuous.\n\n", P.nbinary,
                P.ninteger);

  const int used_objno = P.nobj == 0 ? -1 : objno;
  if (used_objno >= P.nobj) {
    std::fprintf(stderr, "ipopt: objno=%d but %s has %d objectives\n", opt.objno, nlpath.c_str(), P.nobj);
    return 1;
  }
  last.set_problem(P, used_objno);
  // A checkpoint between phases that finds a stop request ends the run with the last point.
  auto stop_here = [&] {
    claim_sol(stop, *watchdog);
    return write_stopped_sol(last, stop, solpath, opt.wantsol, print_normally);
  };
  if (stop.requested()) return stop_here();
  t0 = steady_seconds();
  // ldlt keeps the dense per-term blocks: without them its static order finds fewer partners for
  // zero diagonals, and Ipopt regularizes far more often
  Evaluator ev(P, used_objno, opt.ldlt ? Evaluator::HessianPattern::term_blocks : Evaluator::HessianPattern::structural);
  double t_setup = steady_seconds() - t0;

  if (eval_only) {
    print_eval_at_x0(P, ev, used_objno, t_read, t_setup);
    return 0;
  }
  if (stop.requested()) return stop_here();

  const double sign = (used_objno >= 0 && P.obj_sense[used_objno] == 1) ? -1.0 : 1.0;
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
    Ipopt::ApplicationReturnStatus rs = Ipopt::Internal_Error;
    double ts = steady_seconds();
    if (!run_ipopt(P, ev, sign, opt, stop, last, st, res, rs)) return 1;
    t_solve = steady_seconds() - ts;
    if (!silenced(opt)) {
      if (opt.ldlt) print_factor_summary(stdout, "ldlt", ldlt_stats());
      if (opt.spral) print_factor_summary(stdout, "spral", spral_stats());
    }
    code = solve_code(res, rs, stop, msg);
    if (!res.finalized) {
      bool binary = false;
      res.x = res.stopped != StopReason::none ? last.snapshot(binary).primals : P.x0;
      res.lambda.assign(P.m, 0.0);
    }
  }

  // .sol
  SolData sd = sol_skeleton(P, used_objno);
  sd.message = sol_message(msg);
  for (int i = 0; i < P.m; ++i) sd.duals[i] = ampl_dual(res.lambda[i], sign);
  sd.primals = res.x;
  sd.solve_result_num = code;
  if (res.has_bound_multipliers) sd.suffixes = bound_multiplier_suffixes(res, sign);
  claim_sol(stop, *watchdog);
  if (!write_sol_file(solpath, P.binary, sd)) {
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

  if (!stats_path.empty()) write_stats(stats_path, t_read, t_setup, t_solve, st, ev, code, res.obj);
  return 0;
}
