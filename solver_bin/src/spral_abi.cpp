// spral_abi.cpp - MA27ID/AD/BD/CD entry points over SPRAL SSIDS (see spral_abi.hpp).
#include "spral_abi.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <dlfcn.h>
#include <memory>
#include <vector>

#include "HSLLoader.h"
#include "ssids_api.hpp"
#include "stopwatch.hpp"

namespace nlsolve {

namespace {

SpralSetup g_setup;
SsidsApi g_api;
FactorStats g_stats;

// One pattern of Ipopt's: the lower triangle by columns, where each of Ipopt's entries goes, and
// SSIDS's analysis and factors once made.
struct Factor {
  int n = 0;
  std::vector<int64_t> p;
  std::vector<int> i, slot;
  std::vector<double> x;
  void* akeep = nullptr;
  void* fkeep = nullptr;
  ~Factor() {
    if (akeep || fkeep) g_api.release(&akeep, &fkeep);
  }
};

std::vector<std::unique_ptr<Factor>>& factors() {
  static std::vector<std::unique_ptr<Factor>> all;
  return all;
}

Factor* lookup(ipfint handle) {
  auto& all = factors();
  return handle >= 1 && static_cast<size_t>(handle) <= all.size() ? all[handle - 1].get() : nullptr;
}

SsidsOptions options(double u) {
  SsidsOptions o;
  g_api.default_options(&o);
  o.array_base = 0;
  o.print_level = -1;
  o.ordering = g_setup.ordering == "amd" ? 0 : g_setup.ordering == "metis" ? 1 : 2;
  if (g_setup.ordering == "matching") o.scaling = 3;   // the scaling the matching ordering computes
  o.u = std::min(std::max(u, 0.0), 0.5);
  return o;
}

void spral_ma27id(ipfint* icntl, double* cntl) {
  for (int k = 0; k < 30; ++k) icntl[k] = 0;
  for (int k = 0; k < 5; ++k) cntl[k] = 0.0;
  cntl[0] = 1e-8;
}

void spral_ma27ad(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, ipfint* iw, ipfint* liw,
                  ipfint* ikeep, ipfint* iw1, ipfint* nsteps, ipfint* iflag, ipfint* icntl, double* cntl,
                  ipfint* info, double* ops) {
  for (int k = 0; k < 20; ++k) info[k] = 0;
  auto f = std::make_unique<Factor>();
  f->n = *n;
  std::vector<std::pair<long, ipfint>> keyed(*nz);   // (column * n + row, entry), lower triangle
  for (ipfint k = 0; k < *nz; ++k) {
    const long r = std::max(irn[k], icn[k]) - 1, c = std::min(irn[k], icn[k]) - 1;
    if (c < 0 || r >= *n) {
      info[0] = *iflag = 1;   // MA27: an index out of range
      return;
    }
    keyed[k] = {c * *n + r, k};
  }
  std::sort(keyed.begin(), keyed.end());
  f->p.assign(*n + 1, 0);
  f->slot.assign(*nz, 0);
  for (size_t q = 0; q < keyed.size(); ++q) {
    if (q == 0 || keyed[q].first != keyed[q - 1].first) {
      f->i.push_back(static_cast<int>(keyed[q].first % *n));
      ++f->p[keyed[q].first / *n + 1];
    }
    f->slot[keyed[q].second] = static_cast<int>(f->i.size()) - 1;
  }
  for (int j = 0; j < *n; ++j) f->p[j + 1] += f->p[j];
  f->x.assign(f->i.size(), 0.0);
  factors().push_back(std::move(f));
  ikeep[0] = static_cast<ipfint>(factors().size());
  *nsteps = 1;
  *ops = 0.0;
  info[4] = *nz;   // NRLNEC: A only carries the values in
  info[5] = 1;     // NIRNEC: IW only carries the handle
  *iflag = 0;
}

void spral_ma27bd(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, double* a, ipfint* la, ipfint* iw,
                  ipfint* liw, ipfint* ikeep, ipfint* nsteps, ipfint* maxfrt, ipfint* iw1, ipfint* icntl,
                  double* cntl, ipfint* info) {
  for (int k = 0; k < 20; ++k) info[k] = 0;
  Factor* f = lookup(ikeep[0]);
  if (!f || *liw < 1) {
    info[0] = -1;
    return;
  }
  iw[0] = ikeep[0];
  *maxfrt = 1;
  dump_if_listed(g_setup.dump, g_stats.factorizations + 1, *n, *nz, irn, icn, a);
  const Stopwatch watch(g_stats.factor_seconds);
  std::fill(f->x.begin(), f->x.end(), 0.0);
  for (ipfint k = 0; k < *nz; ++k) f->x[f->slot[k]] += a[k];
  const SsidsOptions opt = options(cntl[0]);
  SsidsInform inform;
  if (!f->akeep) {
    const Stopwatch order_watch(g_stats.order_seconds);
    std::vector<int> order;
    if (g_setup.ordering == "amd") {
      std::vector<int> p(f->p.begin(), f->p.end());
      order = amd_positions(f->n, p, f->i);
    }
    g_api.analyse(false, f->n, order.empty() ? nullptr : order.data(), f->p.data(), f->i.data(), f->x.data(),
                  &f->akeep, &opt, &inform);
    ++g_stats.orders;
    if (inform.flag < 0) {
      std::fprintf(stderr, "ipopt: SPRAL SSIDS analysis failed (flag %d)\n", inform.flag);
      info[0] = -1;
      return;
    }
  }
  g_api.factor(false, f->p.data(), f->i.data(), f->x.data(), nullptr, f->akeep, &f->fkeep, &opt, &inform);
  ++g_stats.factorizations;
  if (inform.flag < 0) {
    std::fprintf(stderr, "ipopt: SPRAL SSIDS factorization failed (flag %d)\n", inform.flag);
    info[0] = -1;
    return;
  }
  g_stats.factor_entries = inform.num_factor;
  g_stats.factor_flops = static_cast<double>(inform.num_flops);
  g_stats.total_flops += static_cast<double>(inform.num_flops);
  const bool singular = inform.matrix_rank < f->n;
  g_stats.singular += singular;
  info[0] = singular ? 3 : 0;
  info[1] = inform.matrix_rank;
  info[14] = inform.num_neg;
}

void spral_ma27cd(ipfint* n, double* a, ipfint* la, ipfint* iw, ipfint* liw, double* w, ipfint* maxfrt, double* rhs,
                  ipfint* iw1, ipfint* nsteps, ipfint* icntl, double* cntl) {
  Factor* f = lookup(iw[0]);
  if (!f || !f->fkeep) return;
  const Stopwatch watch(g_stats.solve_seconds);
  ++g_stats.solves;
  const SsidsOptions opt = options(cntl[0]);
  SsidsInform inform;
  g_api.solve1(0, rhs, f->akeep, f->fkeep, &opt, &inform);
}

}  // namespace

bool register_spral_as_ma27(const SpralSetup& setup, std::string& err) {
  // SSIDS refuses to run unless OpenMP cancellation is on, which the OpenMP runtime reads from the
  // environment when it is loaded: here, with libspral, since the driver links no OpenMP itself
  setenv("OMP_CANCELLATION", "TRUE", 0);
  if (!load_ssids(setup.library, g_api, err)) return false;
  using SetThreads = void (*)(int);
  if (auto set_threads = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "omp_set_num_threads")))
    set_threads(setup.threads);
  g_setup = setup;
  g_stats = FactorStats();
  g_stats.ordering = g_setup.ordering.c_str();
  g_stats.kernel = "ssids";
  LSL_setMA27(spral_ma27ad, spral_ma27bd, spral_ma27cd, spral_ma27id);
  return true;
}

FactorStats spral_stats() { return g_stats; }

std::string default_spral_library() {
  if (const char* path = std::getenv("SPRAL_LIBRARY"); path && *path) return path;
  char exe[4096];
  const ssize_t length = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (length <= 0) return "libspral.so";
  std::string folder(exe, static_cast<size_t>(length));
  folder = folder.substr(0, folder.rfind('/'));          // solver_bin/bin
  return folder.substr(0, folder.rfind('/')) + "/lib/libspral.so";
}

}  // namespace nlsolve
