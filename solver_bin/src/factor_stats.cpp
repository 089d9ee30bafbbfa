// factor_stats.cpp - the summary line of a solve's factorizations (see factor_stats.hpp).
#include "factor_stats.hpp"

namespace nlsolve {

void print_factor_summary(std::FILE* out, const char* solver, const FactorStats& s) {
  if (s.factorizations == 0) return;
  std::fprintf(out,
               "%s summary: factorizations=%ld singular=%ld orders=%ld symbolic_s=%.6f numeric_s=%.6f solves=%ld "
               "solve_s=%.6f factor_entries=%ld factor_flops=%.6g total_flops=%.6g ordering=%s kernel=%s\n",
               solver, s.factorizations, s.singular, s.orders, s.order_seconds, s.factor_seconds - s.order_seconds,
               s.solves, s.solve_seconds, s.factor_entries, s.factor_flops, s.total_flops, s.ordering, s.kernel);
}

}  // namespace nlsolve
