// ldltcheck.cpp - SparseLDLT on one matrix or a sequence of them, for the tests:
//   ldltcheck [amd|metis|auto [auto|simplicial|supernodal [1|2]]] < matrices   (the last: threads)
//
// Input (whitespace separated), per matrix: n nz, then nz lines "row col value" (0-based), then n
// right-hand-side values.  One factorization object takes them all in turn, as Ipopt's calls do:
// a matrix with the pattern of the one before only brings new values, any other a new pattern.
// Output per matrix: "singular rank orders" or "ok negatives factor_entries supernodes
// widest_supernode orders" followed by the n solution values, one per line (orders: the orders
// chosen so far); with the threads given, "matrix K: T threads" on stderr (those it ran on).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "blas_threads.hpp"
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
  if (argc > 3) {
    if (std::strcmp(argv[3], "1") && std::strcmp(argv[3], "2")) {
      std::fprintf(stderr, "ldltcheck: the threads are 1 or 2\n");
      return 2;
    }
    if (!std::strcmp(argv[3], "2") && !nlsolve::thread_safe_blas()) {
      std::fprintf(stderr, "ldltcheck: two threads need a BLAS that two threads may call at once\n");
      return 2;
    }
    f.set_threads(std::atoi(argv[3]));
  }
  std::vector<int> row, col, last_row, last_col;
  int last_n = 0;
  for (int matrix = 1;; ++matrix) {
    int n = 0, nz = 0;
    const int got = std::scanf("%d %d", &n, &nz);
    if (got == EOF && matrix > 1) break;
    if (got != 2 || n < 1 || nz < 0) {
      std::fprintf(stderr, "ldltcheck: matrix %d: expected 'n nz' first\n", matrix);
      return 2;
    }
    row.assign(nz, 0);
    col.assign(nz, 0);
    std::vector<double> val(nz), b(n);
    for (int k = 0; k < nz; ++k)
      if (std::scanf("%d %d %lf", &row[k], &col[k], &val[k]) != 3) {
        std::fprintf(stderr, "ldltcheck: matrix %d, entry %d: expected 'row col value'\n", matrix, k + 1);
        return 2;
      }
    for (int i = 0; i < n; ++i)
      if (std::scanf("%lf", &b[i]) != 1) {
        std::fprintf(stderr, "ldltcheck: matrix %d: right-hand side %d missing\n", matrix, i + 1);
        return 2;
      }
    if (n != last_n || row != last_row || col != last_col) {
      if (!f.set_pattern(n, nz, row.data(), col.data())) {
        std::fprintf(stderr, "ldltcheck: matrix %d: an index is out of range\n", matrix);
        return 2;
      }
      last_n = n;
      last_row = row;
      last_col = col;
    }
    const nlsolve::SparseLDLT::Status status = f.factor(val.data());
    if (argc > 3) std::fprintf(stderr, "matrix %d: %d threads\n", matrix, f.threads_used());
    if (status != nlsolve::SparseLDLT::Status::ok) {
      std::printf("singular %d %ld\n", f.rank(), f.orders());
      continue;
    }
    f.solve(b.data());
    std::printf("ok %d %ld %d %d %ld\n", f.negatives(), f.factor_entries(),
                f.chosen_kernel() == nlsolve::SparseLDLT::Kernel::supernodal ? f.supernodes() : 0,
                f.widest_supernode(), f.orders());
    for (double x : b) std::printf("%.17g\n", x);
  }
  return 0;
}
