// console.hpp - Ipopt's console log with the linear solver named as the one that runs.
// ldlt reaches Ipopt through its MA27 interface (ma27_abi.hpp), so Ipopt's own banner would say
// "running with linear solver ma27"; with ldlt the application gets a console journal of ours,
// which Ipopt sets to print_level like its own and which says ldlt.
#pragma once
#include "IpIpoptApplication.hpp"

namespace nlsolve {

// An IpoptApplication whose console (stdout) names the linear solver that runs: Ipopt's own
// console, or, with ldlt, one that reads "linear solver ma27" as "linear solver ldlt".
Ipopt::SmartPtr<Ipopt::IpoptApplication> make_application(bool ldlt);

}  // namespace nlsolve
