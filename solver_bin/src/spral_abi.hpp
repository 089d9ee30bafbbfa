// spral_abi.hpp - SPRAL's SSIDS behind the MA27 calling convention, so that Ipopt 3.11 can use it.
//
// Debian's Ipopt 3.11 has no SPRAL interface (3.14 has); like ldlt (ma27_abi.hpp), SSIDS reaches it
// through the MA27 routines of Ipopt's HSL loader: MA27AD keeps the pattern, MA27BD analyses it at
// the first call (the matching ordering needs values) and factorizes with threshold pivoting,
// pivot tolerance CNTL(1) (Ipopt's ma27_pivtol, raised by Ipopt when a solve is inaccurate),
// returning the rank in INFO(2) and the negative eigenvalues in INFO(15); MA27CD solves.
// libspral.so (the cmeel-spral wheel) is opened at run time, so the driver runs without it until
// linear_solver=spral is asked for.
#pragma once
#include <string>

#include "factor_stats.hpp"
#include "kkt_dump.hpp"

namespace nlsolve {

struct SpralSetup {
  std::string library;          // path of libspral.so
  std::string ordering = "amd";  // amd (SuiteSparse AMD, handed to SSIDS), metis or matching
  int threads = 1;              // OpenMP threads of SSIDS
  KktDumpSetup dump;
};

// Opens the library and registers SSIDS as Ipopt's MA27; false with err when it cannot be loaded.
bool register_spral_as_ma27(const SpralSetup& setup, std::string& err);
FactorStats spral_stats();
// Where libspral.so is looked for when spral_library is not given: $SPRAL_LIBRARY, then
// solver_bin/lib/libspral.so beside the driver's bin/ (setup.sh links it there from the wheel).
std::string default_spral_library();

}  // namespace nlsolve
