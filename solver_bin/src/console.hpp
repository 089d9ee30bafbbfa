// console.hpp - Ipopt's console log with the linear solver named as the one that runs.
// ldlt and spral reach Ipopt through its MA27 interface (ma27_abi.hpp, spral_abi.hpp), so Ipopt's
// own banner would say "running with linear solver ma27"; with them the application gets a console
// journal of ours, which Ipopt sets to print_level like its own and which names the solver.
#pragma once
#include <string>

#include "IpIpoptApplication.hpp"

namespace nlsolve {

// An IpoptApplication whose console (stdout) names the linear solver that runs: Ipopt's own
// console, or, for a solver of the driver's behind Ipopt's MA27 interface (name: "ldlt", "spral"),
// one that reads "linear solver ma27" as "linear solver <name>".
Ipopt::SmartPtr<Ipopt::IpoptApplication> make_application(const std::string& name);

}  // namespace nlsolve
