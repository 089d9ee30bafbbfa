// sol_writer.hpp - AMPL .sol files, text and binary (see README.md for the binary layout).
#pragma once
#include <string>
#include <vector>

#include "suffix.hpp"

namespace nlsolve {

struct SolData {
  std::string message;            // may hold several lines, never an empty one
  std::vector<long> options;      // AMPL options from header line 1 (without the count)
  bool has_vbtol = false;
  double vbtol = 0.0;
  int ncon = 0, nvar = 0;
  std::vector<double> duals;      // AMPL sign convention, length ncon (or empty)
  std::vector<double> primals;    // length nvar (or empty)
  int objno = 0;                  // 0-based index of the objective used (0 when there is none)
  int solve_result_num = 0;
  std::vector<Suffix> suffixes;   // written after the objno line, as AMPL's library does
};

// Both write to path+".tmp" and rename, so a crash never leaves a partial .sol behind.
// They return false (with errno set) when the file cannot be written.
bool write_sol_text(const std::string& path, const SolData& s);
bool write_sol_binary(const std::string& path, const SolData& s);

}  // namespace nlsolve
