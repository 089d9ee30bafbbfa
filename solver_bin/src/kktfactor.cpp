// kktfactor.cpp - factorizes a KKT dump (kkt_dump.hpp) with one sparse symmetric indefinite solver
// and prints one JSON line: analysis, factorization and solve seconds (best of the repeats), the
// entries of the factor, the negative eigenvalues and the relative residual of one solve.
//
//   kktfactor FILE SOLVER ORDERING [REPEATS [FIRST]]
//     ldlt    amd|metis                  the driver's SparseLDLT (static pivots); with FIRST, a dump of
//                                        the same pattern, its order is chosen on FIRST's values, as in
//                                        a solve, where the first factorization decides it
//     mumps   amd|amf|scotch|pord|qamd   Debian's sequential MUMPS, the options Ipopt 3.11 sets
//     spral   metis|amd|matching         SPRAL SSIDS, loaded from $SPRAL_LIBRARY
//     pardiso amd|metis                  MKL PARDISO (mtype -2), loaded from $MKL_LIBRARY
// Threads come from OMP_NUM_THREADS (SPRAL, PARDISO, ldlt with 1 or 2; MUMPS is sequential here). The
// libraries of SPRAL and MKL are opened at run time, so that the driver never depends on them.
#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <dmumps_c.h>

#include "kkt_dump.hpp"
#include "ldlt.hpp"
#include "ssids_api.hpp"

using namespace nlsolve;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "kktfactor: %s\n", what.c_str());
  std::exit(2);
}

// The lower triangle by columns, rows ascending, duplicates summed, every diagonal entry present
// (PARDISO needs them; an absent one is an explicit zero).
struct Csc {
  int n = 0;
  std::vector<int> p, i;
  std::vector<double> x;
};

Csc lower_csc(const KktMatrix& m) {
  const int n = m.n;
  std::vector<std::vector<std::pair<int, double>>> columns(n);
  for (int j = 0; j < n; ++j) columns[j].push_back({j, 0.0});
  for (size_t k = 0; k < m.row.size(); ++k) columns[m.col[k]].push_back({m.row[k], m.val[k]});
  Csc a;
  a.n = n;
  a.p.assign(1, 0);
  for (auto& c : columns) {
    std::sort(c.begin(), c.end(), [](const auto& l, const auto& r) { return l.first < r.first; });
    for (size_t q = 0; q < c.size(); ++q) {
      if (!a.i.empty() && static_cast<int>(a.i.size()) > a.p.back() && a.i.back() == c[q].first) {
        a.x.back() += c[q].second;
      } else {
        a.i.push_back(c[q].first);
        a.x.push_back(c[q].second);
      }
    }
    a.p.push_back(static_cast<int>(a.i.size()));
  }
  return a;
}

// y = A x for the symmetric matrix of the lower triangle a.
std::vector<double> multiply(const Csc& a, const std::vector<double>& x) {
  std::vector<double> y(a.n, 0.0);
  for (int j = 0; j < a.n; ++j)
    for (int q = a.p[j]; q < a.p[j + 1]; ++q) {
      const int r = a.i[q];
      y[r] += a.x[q] * x[j];
      if (r != j) y[j] += a.x[q] * x[r];
    }
  return y;
}

double relative_residual(const Csc& a, const std::vector<double>& x, const std::vector<double>& b) {
  std::vector<double> ax = multiply(a, x);
  double r = 0.0, s = 0.0;
  for (int k = 0; k < a.n; ++k) {
    r = std::max(r, std::fabs(ax[k] - b[k]));
    s = std::max(s, std::fabs(b[k]));
  }
  return std::isfinite(r) ? r / s : INFINITY;
}

// What one solver reports for one repeat.
struct Run {
  double analyse = 0.0, factor = 0.0, solve = 0.0;
  long entries = 0;       // entries of L with D (diagonal included)
  double flops = 0.0;     // as the solver counts them (0 when it does not)
  int negatives = -1;
  bool ok = true;         // factorized without a singular or failed report
  std::string note;
  std::vector<double> x;  // the solution of the one solve
};

// FIRST of kktfactor's command line: the values the ldlt order is chosen on (empty: a's own).
std::vector<double> g_first_values;

Run run_ldlt(const Csc& a, const std::string& ordering, const std::vector<double>& b) {
  std::vector<int> row, col;
  for (int j = 0; j < a.n; ++j)
    for (int q = a.p[j]; q < a.p[j + 1]; ++q) row.push_back(a.i[q]), col.push_back(j);
  SparseLDLT f;
  if (const char* threads = std::getenv("OMP_NUM_THREADS")) f.set_threads(std::atoi(threads));
  if (ordering == "amd") f.set_ordering(SparseLDLT::Ordering::amd);
  else if (ordering == "metis") f.set_ordering(SparseLDLT::Ordering::metis);
  else fail("ldlt orderings: amd, metis; got " + ordering);
  Run r;
  f.set_pattern(a.n, static_cast<int>(row.size()), row.data(), col.data());
  SparseLDLT::Status st = f.factor(g_first_values.empty() ? a.x.data() : g_first_values.data());
  st = f.factor(a.x.data());   // may choose again: a matrix with fewer zero diagonals than the first
  r.analyse = f.order_seconds();
  // the numeric factorization Ipopt repeats every iteration: the same pattern, the order kept
  double t = now();
  st = f.factor(a.x.data());
  r.factor = now() - t;
  r.ok = st == SparseLDLT::Status::ok;
  if (!r.ok) r.note = "singular (rank " + std::to_string(f.rank()) + ")";
  r.entries = f.factor_entries() + a.n;
  r.flops = f.factor_flops();
  r.negatives = r.ok ? f.negatives() : -1;
  r.x = b;
  t = now();
  if (r.ok) f.solve(r.x.data());
  r.solve = now() - t;
  return r;
}

Run run_mumps(const Csc& a, const std::string& ordering, const std::vector<double>& b) {
  // ICNTL(7): 0 AMD, 2 AMF, 3 SCOTCH, 4 PORD, 6 QAMD (Debian's build has no METIS)
  const std::vector<std::pair<std::string, int>> orders = {{"amd", 0}, {"amf", 2}, {"scotch", 3}, {"pord", 4}, {"qamd", 6}};
  int icntl7 = -1;
  for (const auto& o : orders)
    if (o.first == ordering) icntl7 = o.second;
  if (icntl7 < 0) fail("mumps orderings: amd, amf, scotch, pord, qamd; got " + ordering);
  std::vector<int> irn, jcn;
  for (int j = 0; j < a.n; ++j)
    for (int q = a.p[j]; q < a.p[j + 1]; ++q) irn.push_back(a.i[q] + 1), jcn.push_back(j + 1);
  std::vector<double> values(a.x);
  DMUMPS_STRUC_C id;
  std::memset(&id, 0, sizeof id);
  id.job = -1;
  id.par = 1;
  id.sym = 2;
  id.comm_fortran = -987654;   // MPI_COMM_WORLD of the sequential library
  dmumps_c(&id);
  id.icntl[0] = id.icntl[1] = id.icntl[2] = -1;
  id.icntl[3] = 0;
  // what Ipopt 3.11's MUMPS interface sets by default: permuting scaling 7, scaling 77, pivot
  // tolerance 1e-6, 1000% more working space than estimated, no iterative refinement
  id.icntl[5] = 7;
  id.icntl[6] = icntl7;
  id.icntl[7] = 77;
  id.icntl[9] = 0;
  id.icntl[12] = 1;
  id.icntl[13] = 1000;
  id.cntl[0] = 1e-6;
  id.n = a.n;
  id.nnz = static_cast<MUMPS_INT8>(irn.size());
  id.irn = irn.data();
  id.jcn = jcn.data();
  id.a = values.data();
  Run r;
  double t = now();
  id.job = 1;
  dmumps_c(&id);
  r.analyse = now() - t;
  if (id.infog[0] < 0) fail("MUMPS analysis: INFOG(1) = " + std::to_string(id.infog[0]));
  if (id.infog[6] != icntl7) r.note = "ordering used: INFOG(7) = " + std::to_string(id.infog[6]);
  for (int repeat = 0; repeat < 2; ++repeat) {
    t = now();
    id.job = 2;
    dmumps_c(&id);
    r.factor = now() - t;
  }
  r.ok = id.infog[0] >= 0;
  if (!r.ok) r.note = "INFOG(1) = " + std::to_string(id.infog[0]);
  r.entries = id.infog[28];
  r.flops = id.rinfog[2];
  r.negatives = r.ok ? id.infog[11] : -1;
  r.x = b;
  if (r.ok) {
    id.rhs = r.x.data();
    t = now();
    id.job = 3;
    dmumps_c(&id);
    r.solve = now() - t;
  }
  id.job = -2;
  dmumps_c(&id);
  return r;
}

void* open_library(const char* variable) {
  const char* path = std::getenv(variable);
  if (!path || !*path) fail(std::string("set ") + variable + " to the library's path");
  void* handle = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
  if (!handle) fail(std::string("cannot open ") + path + ": " + dlerror());
  return handle;
}

template <class F>
F symbol(void* library, const char* name) {
  void* s = dlsym(library, name);
  if (!s) fail(std::string("no symbol ") + name + ": " + dlerror());
  return reinterpret_cast<F>(s);
}

Run run_spral(const Csc& a, const std::string& ordering, const std::vector<double>& b) {
  const char* library = std::getenv("SPRAL_LIBRARY");
  if (!library || !*library) fail("set SPRAL_LIBRARY to the path of libspral.so");
  SsidsApi api;
  std::string err;
  if (!load_ssids(library, api, err)) fail(err);
  SsidsOptions opt;
  api.default_options(&opt);
  opt.array_base = 0;
  opt.print_level = -1;
  opt.u = 1e-8;   // Ipopt 3.14's spral_u: Ipopt raises it itself when a solve is inaccurate
  std::vector<int> order;
  if (ordering == "metis") {
    opt.ordering = 1;
  } else if (ordering == "amd") {
    opt.ordering = 0;
    order = amd_positions(a.n, a.p, a.i);
  } else if (ordering == "matching") {
    opt.ordering = 2;
    opt.scaling = 3;
  } else {
    fail("spral orderings: metis, amd, matching; got " + ordering);
  }
  std::vector<int64_t> ptr(a.p.begin(), a.p.end());
  void *akeep = nullptr, *fkeep = nullptr;
  SsidsInform inform;
  Run r;
  double t = now();
  api.analyse(false, a.n, order.empty() ? nullptr : order.data(), ptr.data(), a.i.data(), a.x.data(), &akeep, &opt, &inform);
  r.analyse = now() - t;
  if (inform.flag < 0) fail("SSIDS analysis: flag " + std::to_string(inform.flag));
  for (int repeat = 0; repeat < 2; ++repeat) {
    t = now();
    api.factor(false, ptr.data(), a.i.data(), a.x.data(), nullptr, akeep, &fkeep, &opt, &inform);
    r.factor = now() - t;
  }
  r.ok = inform.flag >= 0 && inform.matrix_rank == a.n;
  if (!r.ok) r.note = "flag " + std::to_string(inform.flag) + ", rank " + std::to_string(inform.matrix_rank);
  r.entries = inform.num_factor;
  r.flops = static_cast<double>(inform.num_flops);
  r.negatives = inform.flag >= 0 ? inform.num_neg : -1;
  if (inform.num_delay > 0) r.note += (r.note.empty() ? "" : "; ") + std::to_string(inform.num_delay) + " delayed pivots";
  r.x = b;
  t = now();
  if (inform.flag >= 0) api.solve1(0, r.x.data(), akeep, fkeep, &opt, &inform);
  r.solve = now() - t;
  api.release(&akeep, &fkeep);
  return r;
}

Run run_pardiso(const Csc& a, const std::string& ordering, const std::vector<double>& b) {
  void* lib = open_library("MKL_LIBRARY");
  using Pardiso = void (*)(void*, const int*, const int*, const int*, const int*, const int*, const double*, const int*,
                           const int*, int*, const int*, int*, const int*, double*, double*, int*);
  auto pardiso = symbol<Pardiso>(lib, "pardiso");
  int iparm[64] = {0};
  iparm[0] = 1;            // not the defaults
  if (ordering == "amd") iparm[1] = 0;          // minimum degree
  else if (ordering == "metis") iparm[1] = 2;   // METIS nested dissection
  else fail("pardiso orderings: amd, metis; got " + ordering);
  iparm[7] = 0;            // no iterative refinement
  iparm[9] = 8;            // pivot perturbation 1e-8
  iparm[10] = 1;           // symmetric scaling and
  iparm[12] = 1;           // weighted matching, as advised for saddle-point matrices
  iparm[17] = -1;          // report the entries of the factor
  iparm[18] = -1;          // and its Mflop
  iparm[20] = 1;           // Bunch-Kaufman 1x1 and 2x2 pivots
  iparm[34] = 1;           // 0-based indices
  // the lower triangle by columns is the upper triangle by rows
  void* pt[64] = {nullptr};
  const int maxfct = 1, mnum = 1, mtype = -2, nrhs = 1, msglvl = 0, n = a.n;
  int error = 0, phase = 11;
  std::vector<double> x(n), rhs(b);
  Run r;
  double t = now();
  pardiso(pt, &maxfct, &mnum, &mtype, &phase, &n, a.x.data(), a.p.data(), a.i.data(), nullptr, &nrhs, iparm, &msglvl,
          nullptr, nullptr, &error);
  r.analyse = now() - t;
  if (error != 0) fail("PARDISO analysis: error " + std::to_string(error));
  for (int repeat = 0; repeat < 2; ++repeat) {
    phase = 22;
    t = now();
    pardiso(pt, &maxfct, &mnum, &mtype, &phase, &n, a.x.data(), a.p.data(), a.i.data(), nullptr, &nrhs, iparm, &msglvl,
            nullptr, nullptr, &error);
    r.factor = now() - t;
  }
  r.ok = error == 0;
  if (!r.ok) r.note = "error " + std::to_string(error);
  if (iparm[13] > 0) r.note += (r.note.empty() ? "" : "; ") + std::to_string(iparm[13]) + " perturbed pivots";
  r.entries = iparm[17];
  r.flops = iparm[18] * 1e6;
  r.negatives = r.ok ? iparm[22] : -1;
  phase = 33;
  t = now();
  if (r.ok)
    pardiso(pt, &maxfct, &mnum, &mtype, &phase, &n, a.x.data(), a.p.data(), a.i.data(), nullptr, &nrhs, iparm, &msglvl,
            rhs.data(), x.data(), &error);
  r.solve = now() - t;
  r.x = x;
  phase = -1;
  pardiso(pt, &maxfct, &mnum, &mtype, &phase, &n, nullptr, a.p.data(), a.i.data(), nullptr, &nrhs, iparm, &msglvl,
          nullptr, nullptr, &error);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || argc > 6) {
    std::fprintf(stderr, "usage: kktfactor FILE ldlt|mumps|spral|pardiso ORDERING [REPEATS [FIRST]]\n");
    return 2;
  }
  const std::string path = argv[1], solver = argv[2], ordering = argv[3];
  const int repeats = argc >= 5 ? std::atoi(argv[4]) : 1;
  if (repeats < 1) fail("REPEATS must be a positive integer");
  KktMatrix m;
  std::string err;
  if (!read_kkt_dump(path, m, err)) fail(err);
  const Csc a = lower_csc(m);
  if (argc == 6) {
    KktMatrix first;
    if (!read_kkt_dump(argv[5], first, err)) fail(err);
    const Csc f = lower_csc(first);
    if (f.p != a.p || f.i != a.i) fail(std::string(argv[5]) + ": not the pattern of " + path);
    g_first_values = f.x;
  }
  std::mt19937_64 random(1);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> truth(a.n);
  for (double& v : truth) v = uniform(random);
  const std::vector<double> b = multiply(a, truth);
  std::function<Run(const Csc&, const std::string&, const std::vector<double>&)> run;
  if (solver == "ldlt") run = run_ldlt;
  else if (solver == "mumps") run = run_mumps;
  else if (solver == "spral") run = run_spral;
  else if (solver == "pardiso") run = run_pardiso;
  else fail("unknown solver " + solver + " (ldlt, mumps, spral, pardiso)");
  Run best;
  for (int k = 0; k < repeats; ++k) {
    Run r = run(a, ordering, b);
    if (k == 0) {
      best = r;
    } else {
      best.analyse = std::min(best.analyse, r.analyse);
      best.factor = std::min(best.factor, r.factor);
      best.solve = std::min(best.solve, r.solve);
    }
  }
  const double residual = best.ok ? relative_residual(a, best.x, b) : INFINITY;
  std::printf("{\"file\": \"%s\", \"solver\": \"%s\", \"ordering\": \"%s\", \"n\": %d, \"constraints\": %d, "
              "\"entries_a\": %d, \"analyse_s\": %.6g, \"factor_s\": %.6g, \"solve_s\": %.6g, \"entries_l\": %ld, "
              "\"flops\": %.6g, \"negatives\": %d, \"ok\": %s, \"residual\": %.3g, \"note\": \"%s\"}\n",
              path.c_str(), solver.c_str(), ordering.c_str(), a.n, m.constraints, a.p[a.n], best.analyse, best.factor,
              best.solve, best.entries, best.flops, best.negatives, best.ok ? "true" : "false",
              std::isfinite(residual) ? residual : -1.0, best.note.c_str());
  return 0;
}
