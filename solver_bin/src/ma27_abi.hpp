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

#include "ldlt.hpp"

namespace nlsolve {

// How the factorizations are done, and which of them are written to files (see kkt_dump.hpp).
struct LdltSetup {
  SparseLDLT::Ordering ordering = SparseLDLT::Ordering::amd;
  SparseLDLT::Kernel kernel = SparseLDLT::Kernel::automatic;
  std::string dump_prefix;        // empty: no dumps
  std::vector<long> dump_at;      // 1-based factorization numbers to dump
  int constraints = 0;            // rows of the problem's constraints: the KKT's negative eigenvalues
};

// Factorizations through the interface so far, and the order of the last factor set up.
struct LdltStats {
  long factorizations = 0;   // MA27BD calls
  long singular = 0;         // of which reported singular
  long orders = 0;           // orders chosen (symbolic analyses) during them
  long solves = 0;           // MA27CD calls
  double factor_seconds = 0.0;  // wall seconds in MA27BD, orders included
  double order_seconds = 0.0;   // of which choosing orders
  double solve_seconds = 0.0;   // wall seconds in MA27CD
  long factor_entries = 0;   // nnz(L) of the last factor, below the diagonal
  double factor_flops = 0.0;     // flops of one factorization in the last factor's order
  double total_flops = 0.0;      // flops of all numeric factorizations (those reported singular included)
  const char* ordering = "";  // "amd" or "metis": what the last factor's order came from
  const char* kernel = "";    // "simplicial" or "supernodal": the last factor's numeric kernel
};

void register_ldlt_as_ma27(const LdltSetup& setup);
LdltStats ldlt_stats();
// The one-line summary of the solve's factorizations (format in the README), or nothing when
// ldlt did not factorize.
void print_ldlt_summary(std::FILE* out);

}  // namespace nlsolve
