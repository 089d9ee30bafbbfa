// options.hpp - AMPL-style solver options: key=value words from the ipopt_options
// environment variable and the command line (the command line wins), the driver's own
// keywords, and everything else handed to Ipopt with the type Ipopt registered for it.
#pragma once
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "IpIpoptApplication.hpp"
#include "ldlt.hpp"

namespace nlsolve {

struct DriverOptions {
  int wantsol = 0;              // AMPL's wantsol bits: 1 write .sol, 2 print primals, 4 print duals, 8 no message
  bool wantsol_set = false;
  double max_wall_time = 0.0;   // seconds; 0 = no limit (enforced by the driver)
  int objno = 1;                // 1-based objective; 0 = none
  bool ldlt = false;            // linear_solver=ldlt: factorize with SparseLDLT through Ipopt's MA27 interface
  SparseLDLT::Ordering ldlt_ordering = SparseLDLT::Ordering::amd;   // ldlt_ordering=amd|metis|auto
  SparseLDLT::Kernel ldlt_kernel = SparseLDLT::Kernel::automatic;   // ldlt_kernel=auto|simplicial|supernodal
  int ldlt_threads = 1;         // ldlt_threads=1|2: threads of the supernodal kernel
  bool spral = false;           // linear_solver=spral: SPRAL SSIDS through Ipopt's MA27 interface
  std::string spral_ordering = "amd";   // spral_ordering=amd|metis|matching
  int spral_threads = 1;        // spral_threads=N: OpenMP threads of SSIDS
  std::string spral_library;    // spral_library=PATH (empty: default_spral_library())
  std::string kkt_dump;         // kkt_dump=PREFIX: write the KKT matrices of kkt_dump_at to PREFIX-K.kkt
  std::vector<long> kkt_dump_at{1};   // kkt_dump_at=K[,K...]: 1-based factorization numbers
  bool halt_on_error = false;   // halt_on_ampl_error=yes: an evaluation error ends the run (exit 1, no .sol)
  std::vector<std::pair<std::string, std::string>> ipopt;   // passed on to Ipopt, in order
};

// Reads the words "a=1 b 2 c=\"x\" d='y'" (key=value, key value, values quoted or not);
// returns false with err set on a malformed list.
bool parse_option_words(const std::vector<std::string>& words, DriverOptions& opt, std::string& err);
// Splits at white space outside single or double quotes.
std::vector<std::string> split_words(const std::string& s);
// A value without the one pair of matching quotes around it, if it has them.
std::string unquote(const std::string& v);

// Prints every keyword the driver takes, one per line (name, then what it does), as ASL's -= does.
void list_options(Ipopt::IpoptApplication& app, std::FILE* out);

// Sets the Ipopt options on app; returns false with err naming the offending option and, for a
// value out of its range, the valid ones (one line: Ipopt's own report is its whole documentation).
bool apply_ipopt_options(Ipopt::IpoptApplication& app, const DriverOptions& opt, std::string& err);

}  // namespace nlsolve
