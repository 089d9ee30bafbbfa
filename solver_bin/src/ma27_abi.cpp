// ma27_abi.cpp - MA27ID/AD/BD/CD entry points over SparseLDLT (see ma27_abi.hpp).
#include "ma27_abi.hpp"

#include <memory>
#include <vector>

#include "HSLLoader.h"
#include "ldlt.hpp"
#include "stopwatch.hpp"

namespace nlsolve {

namespace {

LdltSetup g_setup;
LdltStats g_stats;

std::vector<std::unique_ptr<SparseLDLT>>& factors() {
  static std::vector<std::unique_ptr<SparseLDLT>> all;
  return all;
}

SparseLDLT* lookup(ipfint handle) {
  auto& all = factors();
  return handle >= 1 && static_cast<size_t>(handle) <= all.size() ? all[handle - 1].get() : nullptr;
}

void ldlt_ma27id(ipfint* icntl, double* cntl) {
  for (int i = 0; i < 30; ++i) icntl[i] = 0;
  for (int i = 0; i < 5; ++i) cntl[i] = 0.0;
}

void ldlt_ma27ad(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, ipfint* iw, ipfint* liw,
                 ipfint* ikeep, ipfint* iw1, ipfint* nsteps, ipfint* iflag, ipfint* icntl, double* cntl,
                 ipfint* info, double* ops) {
  for (int i = 0; i < 20; ++i) info[i] = 0;
  std::vector<int> row(*nz), col(*nz);
  for (ipfint k = 0; k < *nz; ++k) {
    row[k] = irn[k] - 1;
    col[k] = icn[k] - 1;
  }
  auto f = std::make_unique<SparseLDLT>();
  f->set_ordering(g_setup.ordering);
  f->set_kernel(g_setup.kernel);
  f->set_threads(g_setup.threads);
  if (*n < 1 || !f->set_pattern(*n, *nz, row.data(), col.data())) {
    info[0] = *iflag = 1;   // MA27: an index out of range
    return;
  }
  factors().push_back(std::move(f));
  ikeep[0] = static_cast<ipfint>(factors().size());
  *nsteps = 1;
  *ops = 0.0;
  info[4] = *nz;   // NRLNEC: A only carries the values in
  info[5] = 1;     // NIRNEC: IW only carries the handle
  *iflag = 0;
}

void ldlt_ma27bd(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, double* a, ipfint* la, ipfint* iw,
                 ipfint* liw, ipfint* ikeep, ipfint* nsteps, ipfint* maxfrt, ipfint* iw1, ipfint* icntl,
                 double* cntl, ipfint* info) {
  for (int i = 0; i < 20; ++i) info[i] = 0;
  SparseLDLT* f = lookup(ikeep[0]);
  if (!f || *liw < 1) {
    info[0] = -1;
    return;
  }
  iw[0] = ikeep[0];
  *maxfrt = 1;
  dump_if_listed(g_setup.dump, g_stats.factorizations + 1, *n, *nz, irn, icn, a);
  const long orders = f->orders();
  const double order_seconds = f->order_seconds();
  SparseLDLT::Status st;
  {
    const Stopwatch watch(g_stats.factor_seconds);
    st = f->factor(a);
  }
  g_stats.orders += f->orders() - orders;
  g_stats.order_seconds += f->order_seconds() - order_seconds;
  ++g_stats.factorizations;
  g_stats.singular += st != SparseLDLT::Status::ok;
  g_stats.factor_entries = f->factor_entries();
  g_stats.factor_flops = f->factor_flops();
  g_stats.total_flops += f->factor_flops();
  g_stats.ordering = f->chosen_ordering() == SparseLDLT::Ordering::metis ? "metis" : "amd";
  g_stats.kernel = f->chosen_kernel() == SparseLDLT::Kernel::supernodal ? "supernodal" : "simplicial";
  g_stats.threads = f->threads_used();
  info[0] = st == SparseLDLT::Status::ok ? 0 : 3;
  info[1] = f->rank();
  info[14] = f->negatives();
}

void ldlt_ma27cd(ipfint* n, double* a, ipfint* la, ipfint* iw, ipfint* liw, double* w, ipfint* maxfrt, double* rhs,
                 ipfint* iw1, ipfint* nsteps, ipfint* icntl, double* cntl) {
  const SparseLDLT* f = lookup(iw[0]);
  if (!f) return;
  const Stopwatch watch(g_stats.solve_seconds);
  ++g_stats.solves;
  f->solve(rhs);
}

}  // namespace

void register_ldlt_as_ma27(const LdltSetup& setup) {
  g_setup = setup;
  LSL_setMA27(ldlt_ma27ad, ldlt_ma27bd, ldlt_ma27cd, ldlt_ma27id);
}

LdltStats ldlt_stats() { return g_stats; }

}  // namespace nlsolve
