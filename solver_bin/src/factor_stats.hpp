// factor_stats.hpp - what a linear solver of the driver (ldlt, spral) did in one solve, and the
// summary line that reports it after Ipopt's log (format in the README).
#pragma once
#include <cstdio>

namespace nlsolve {

struct FactorStats {
  long factorizations = 0;   // MA27BD calls
  long singular = 0;         // of which reported singular
  long orders = 0;           // orders chosen (symbolic analyses) during them
  long solves = 0;           // MA27CD calls
  double factor_seconds = 0.0;  // wall seconds in MA27BD, orders included
  double order_seconds = 0.0;   // of which choosing orders
  double solve_seconds = 0.0;   // wall seconds in MA27CD
  long factor_entries = 0;   // entries of L of the last factor
  double factor_flops = 0.0;     // flops of the last numeric factorization
  double total_flops = 0.0;      // flops of all numeric factorizations (those reported singular included)
  const char* ordering = "";  // where the last factor's order came from
  const char* kernel = "";    // the last factor's numeric kernel
  int threads = 1;            // threads the last factor ran on (ldlt)
};

// "<solver> summary: factorizations=... kernel=..." on one line, or nothing without factorizations.
void print_factor_summary(std::FILE* out, const char* solver, const FactorStats& s);

}  // namespace nlsolve
