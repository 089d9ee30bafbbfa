// ldlt.hpp - a sparse symmetric indefinite LDL^T factorization for Ipopt's KKT systems.
//
// Ipopt needs, per iteration, one or a few factorizations of a symmetric indefinite matrix
// of fixed pattern, the number of negative eigenvalues of each, and solves with it.  For
// the small and medium systems of trajectory problems MUMPS spends most of its time in
// per-call overhead (about 5x the arithmetic); this solver does only the arithmetic:
//   - the ordering is approximate minimum degree (SuiteSparse AMD), adjusted so that a
//     node whose diagonal is zero (a constraint row, a variable without curvature) is
//     eliminated right after a neighbour of its own, which gives it a non-zero pivot; or
//     METIS nested dissection of the graph in which each zero-diagonal node and its matched
//     neighbour are one vertex (the pair is eliminated neighbour first); or whichever of the
//     two gives the fewer entries in L (the count is cheap next to a factorization), AMD's
//     alone for a large matrix (a nested dissection of it takes as long as tens of its
//     factorizations, which on two threads it does not make faster) unless it has no zero
//     diagonal and AMD's factorization would take more than 2e9 flops; the order of a large
//     matrix is chosen again when a later one has at most half the zero diagonals (Ipopt's
//     regularized constraint rows), and a METIS order that left nodes without a partner at
//     every fall in their count (a warm start's first matrix, see factor() in ldlt.cpp);
//   - the order is postordered (same fill, same pivots), then factorized with 1x1 pivots in
//     that static order by one of two kernels: SuiteSparse LDL (libldl), the up-looking sparse
//     LDL^T (T. A. Davis, "Algorithm 849", ACM TOMS 31(4), 2005), or the supernodal LDL^T of
//     supernodal.hpp, whose dense blocks run in BLAS-3; by default the supernodal one when a
//     factorization takes many multiply-adds (dense trailing blocks), as the KKT systems of many
//     coupled vehicles do;
//   - the inertia is the sign count of D (Sylvester's law of inertia);
//   - the matrix is equilibrated first (one pass of symmetric Ruiz scaling);
//   - an order whose L would take more than half of the memory the process may use is not
//     factorized: the matrix is reported singular, and the next one is ordered afresh; nor is
//     the first order of a large matrix whose zero diagonals could not all be paired, when its
//     L would hold more than 8 times the entries of the pattern's own AMD order (a warm start's
//     first matrix: Ipopt regularizes it anyway);
//   - a zero pivot makes the factorization report "singular": Ipopt then regularizes the
//     matrix and asks again.  When the pivot belongs to a node that had a non-zero diagonal
//     when the order was chosen, the order is first recomputed with that node treated as a
//     zero-diagonal one (at most kMaxReorders times per pattern, fewer for large ones).
#pragma once
#include <vector>

#include "supernodal.hpp"

namespace nlsolve {

class SparseLDLT {
 public:
  enum class Ordering { amd, metis, automatic };
  // The numeric kernel: column at a time (SuiteSparse LDL), supernodal, or chosen per order from
  // the multiply-adds of a factorization (the default).
  enum class Kernel { simplicial, supernodal, automatic };
  void set_kernel(Kernel k) { kernel_asked_ = k; }
  // Threads of the supernodal kernel (1 or 2; SupernodalLDLT::factor), from the next order on,
  // and those the current order runs on (1 for the simplicial kernel and for small factors).
  void set_threads(int threads) { threads_ = threads; }
  int threads_used() const { return kernel_ == Kernel::supernodal ? supernodal_.threads_used() : 1; }
  // The kernel of the current order (simplicial or supernodal).
  Kernel chosen_kernel() const { return kernel_; }
  // Ordering used whenever the order is chosen (first factorization, re-orderings); default amd.
  void set_ordering(Ordering o) { ordering_ = o; }
  // The ordering the current order came from (amd or metis).
  Ordering chosen_ordering() const { return chosen_; }

  // Pattern of the matrix: nz entries (row[k], col[k]), 0-based, either triangle, duplicates
  // allowed (their values are summed).  Returns false if an index is out of range.
  bool set_pattern(int n, int nz, const int* row, const int* col);

  enum class Status { ok, singular };
  // Factorizes the matrix with the entry values val[k] (in the order of set_pattern).
  Status factor(const double* val);
  // Negative eigenvalues of the last successful factorization.
  int negatives() const { return negatives_; }
  // Rank found by the last factorization (n when it succeeded).
  int rank() const { return rank_; }
  // Solves A x = b in place.
  void solve(double* b) const;
  // Entries of L of the current order (for statistics and tests).
  long factor_entries() const { return lp_.empty() ? 0 : lp_.back(); }
  // Floating-point operations of one numeric factorization in the current order: the sum over
  // the columns of L of c^2 + 2c, c the entries below the diagonal (c divisions and c(c+1)/2
  // multiply-adds).
  double factor_flops() const { return factor_flops_; }
  // Orders chosen so far (the first, and every re-order), and the wall seconds they took
  // (ordering, symbolic analysis and supernode set-up).
  long orders() const { return orders_; }
  double order_seconds() const { return order_seconds_; }
  // Supernodes of the current order, and the columns of the widest.
  int supernodes() const { return supernodal_.supernodes(); }
  int widest_supernode() const { return supernodal_.widest(); }

 private:
  bool choose_order(const std::vector<char>& zero_diag);
  const std::vector<int>& pattern_amd();
  long plain_entries();
  std::vector<int> amd_order(const std::vector<char>& zero_diag);
  std::vector<int> metis_order(const std::vector<char>& zero_diag, const std::vector<int>& previous,
                               int& unmatched) const;
  long factor_entries_of(const std::vector<int>& perm, double* flops = nullptr) const;
  std::vector<int> postordered(const std::vector<int>& perm, const std::vector<int>& parent) const;
  void permuted_pattern();
  bool symbolic();
  Status numeric(const double* val, int& bad_node);
  void equilibrate();

  int n_ = 0;
  std::vector<int> row_, col_;            // the pattern, lower triangle (row >= col)
  std::vector<int> first_;                // the first entry of the same (row, col) as entry k
  std::vector<int> adj_p_, adj_i_;        // off-diagonal adjacency of A + A^T (CSC)
  std::vector<int> perm_;                 // new index k holds old node perm_[k]
  std::vector<int> amd_;                  // AMD's order of the pattern, before the zero-diagonal pairing
  long plain_entries_ = -1;               // entries of L in amd_ (-1: not counted yet)
  std::vector<int> cp_, ci_, slot_;       // upper triangle of P A P^T (CSC); entry k -> slot_[k]
  std::vector<double> cx_;                // values of S P A P^T S in cp_/ci_ layout
  std::vector<int> parent_, lp_;          // elimination tree, column pointers of L
  std::vector<int> lnz_, flag_, pattern_; // LDL's per-column counts and scratch
  std::vector<int> li_;                   // row indices of L (simplicial kernel)
  std::vector<double> lx_, d_;            // values of L, diagonal D (simplicial kernel)
  std::vector<double> work_;              // LDL's dense scratch Y of the factorization
  SupernodalLDLT supernodal_;             // the supernodal kernel's factor
  Kernel kernel_asked_ = Kernel::automatic;
  int threads_ = 1;
  Kernel kernel_ = Kernel::simplicial;
  std::vector<double> scale_;             // S, in the new order
  std::vector<char> zero_diag_;           // nodes the current order treats as zero-diagonal
  int negatives_ = 0;
  int rank_ = 0;
  int reorders_ = 0;
  long orders_ = 0;
  double order_seconds_ = 0.0;
  double factor_flops_ = 0.0;
  int unmatched_ = 0;                     // zero-diagonal nodes without a partner in a METIS order
  int zero_count_ = 0;                    // zero diagonals of the matrix the order was chosen for
  Ordering ordering_ = Ordering::amd;
  Ordering chosen_ = Ordering::amd;
  mutable std::vector<double> solve_work_;  // dense scratch of solve()
};

}  // namespace nlsolve
