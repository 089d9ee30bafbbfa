// ldltcheck.cpp - SparseLDLT on one matrix, for the tests:
//   ldltcheck [amd|metis|auto [auto|simplicial|supernodal]] < matrix
//
// Input (whitespace separated): n nz, then nz lines "row col value" (0-based), then n
// right-hand-side values.  Output: "singular rank" or "ok negatives factor_entries supernodes
// widest_supernode" followed by the n solution values, one per line.
#include <cstdio>
#include <cstring>
#include <vector>

#include "ldlt.hpp"

int main(int argc, char** argv) {
  nlsolve::SparseLDLT f;
  if (argc > 1) {
    if (!std::strcmp(argv[1], "metis")) f.set_ordering(nlsolve::SparseLDLT::Ordering::metis);
    else if (!std::strcmp(argv[1], "auto")) f.set_ordering(nlsolve::SparseLDLT::Ordering::automatic);
    else if (std::strcmp(argv[1], "amd")) {
      std::fprintf(stderr, "ldltcheck: the ordering is amd, metis or auto\n");
      return 2;
    }
  }
  if (argc > 2) {
    if (!std::strcmp(argv[2], "simplicial")) f.set_kernel(nlsolve::SparseLDLT::Kernel::simplicial);
    else if (!std::strcmp(argv[2], "supernodal")) f.set_kernel(nlsolve::SparseLDLT::Kernel::supernodal);
    else if (std::strcmp(argv[2], "auto")) {
      std::fprintf(stderr, "ldltcheck: the kernel is auto, simplicial or supernodal\n");
      return 2;
    }
  }
  int n = 0, nz = 0;
  if (std::scanf("%d %d", &n, &nz) != 2 || n < 1 || nz < 0) {
    std::fprintf(stderr, "ldltcheck: expected 'n nz' on the first line\n");
    return 2;
  }
  std::vector<int> row(nz), col(nz);
  std::vector<double> val(nz), b(n);
  for (int k = 0; k < nz; ++k)
    if (std::scanf("%d %d %lf", &row[k], &col[k], &val[k]) != 3) {
      std::fprintf(stderr, "ldltcheck: entry %d: expected 'row col value'\n", k + 1);
      return 2;
    }
  for (int i = 0; i < n; ++i)
    if (std::scanf("%lf", &b[i]) != 1) {
      std::fprintf(stderr, "ldltcheck: right-hand side %d missing\n", i + 1);
      return 2;
    }
  if (!f.set_pattern(n, nz, row.data(), col.data())) {
    std::fprintf(stderr, "ldltcheck: an index is out of range\n");
    return 2;
  }
  if (f.factor(val.data()) != nlsolve::SparseLDLT::Status::ok) {
    std::printf("singular %d\n", f.rank());
    return 0;
  }
  f.solve(b.data());
  std::printf("ok %d %ld %d %d\n", f.negatives(), f.factor_entries(),
              f.chosen_kernel() == nlsolve::SparseLDLT::Kernel::supernodal ? f.supernodes() : 0, f.widest_supernode());
  for (double x : b) std::printf("%.17g\n", x);
  return 0;
}
