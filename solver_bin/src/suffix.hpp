// suffix.hpp - AMPL suffixes: named values on variables, constraints, objectives or the problem,
// as read from the S segments of an .nl file and as written after the objno line of a .sol.
#pragma once
#include <string>
#include <vector>

namespace nlsolve {

// AMPL's suffix kind bits (the same in .nl and .sol): bits 0-1 the target, bit 2 real values.
enum : int {
  SUFFIX_VAR = 0,
  SUFFIX_CON = 1,
  SUFFIX_OBJ = 2,
  SUFFIX_PROBLEM = 3,
  SUFFIX_TARGET = 3,   // mask of the target bits
  SUFFIX_REAL = 4,
};

struct Suffix {
  std::string name;
  int kind = 0;                 // SUFFIX_VAR ... SUFFIX_PROBLEM, plus SUFFIX_REAL for real values
  std::vector<int> index;       // 0-based .nl indices of the listed values
  std::vector<double> value;    // one per index (integer values are held exactly as doubles)
};

// The suffix `name` on `target`, or nullptr; when a file repeats a suffix the last one counts.
const Suffix* find_suffix(const std::vector<Suffix>& suffixes, const std::string& name, int target);

// The suffix as n values, 0 where it lists none (all 0 when s is nullptr).
std::vector<double> dense_values(const Suffix* s, int n);

// A real suffix on `target` listing the nonzero entries of `values`, as AMPL's library writes them.
Suffix real_suffix(const std::string& name, int target, const std::vector<double>& values);

}  // namespace nlsolve
