// ma27_abi.hpp - SparseLDLT behind the MA27 calling convention, so that Ipopt can use it.
//
// Ipopt 3.11's HSL loader accepts MA27 routines at run time (LSL_setMA27).  After
// register_ldlt_as_ma27(), Ipopt's option linear_solver=ma27 factorizes with SparseLDLT.
// Only what Ipopt's MA27 interface reads is produced: IFLAG/INFO(1) (0, or 3 when
// singular), INFO(2) the rank, INFO(15) the negative eigenvalues.  The factors live in the
// driver; IKEEP(1) (after analysis) and IW(1) (after factorization) hold their handle.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "factor_stats.hpp"
#include "kkt_dump.hpp"
#include "ldlt.hpp"

namespace nlsolve {

// How the factorizations are done, and which of them are written to files.
struct LdltSetup {
  SparseLDLT::Ordering ordering = SparseLDLT::Ordering::amd;
  SparseLDLT::Kernel kernel = SparseLDLT::Kernel::automatic;
  int threads = 1;
  KktDumpSetup dump;
};

// Factorizations through the interface so far; factor_entries are those below the diagonal.
using LdltStats = FactorStats;

void register_ldlt_as_ma27(const LdltSetup& setup);
LdltStats ldlt_stats();

}  // namespace nlsolve
