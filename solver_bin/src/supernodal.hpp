// supernodal.hpp - the numeric kernel of the driver's LDL^T: a left-looking supernodal LDL^T
// with 1x1 pivots in a given static order, its dense parts done by BLAS-3.
//
// The KKT systems of coupled trajectory problems end in dense blocks (the vehicles' coupling
// through their interval pairs): at 100 vehicles most of a factorization's 1e8 flops fall in
// columns that share their row pattern with their neighbours.  A column-at-a-time kernel such as
// SuiteSparse LDL runs those at about 1 GFlop/s; grouped into supernodes (runs of columns with one
// pattern, kept as dense column-major panels) they become matrix products.  The algorithm is
// the left-looking supernodal Cholesky of CHOLMOD (Y. Chen, T. A. Davis, W. W. Hager
// and S. Rajamanickam, "Algorithm 887: CHOLMOD", ACM TOMS 35(3), 2008), with D kept apart:
//   - supernodes: fundamental ones (parent j+1, one column fewer), then relaxed amalgamation of
//     a supernode into its parent when the explicit zeros this adds stay few (CHOLMOD's rule);
//   - numeric: for each supernode in order, assemble its columns of A, subtract the updates of
//     the supernodes below it that reach its rows (each a product L_d D_d L_d^T of a row slice,
//     by dgemm when large enough to be worth the call, by loops otherwise), then factorize the
//     panel: a blocked LDL^T without pivoting of its diagonal block, which also gives the rows
//     below it;
//   - two threads (optional): the analysis deals the independent subtrees of the elimination
//     tree to two threads (Geist and Ng's subtree-to-processor mapping) and marks the large
//     supernodes above them, whose updates and blocked factorization the threads share;
//   - solves: the forward and backward substitutions over the panels.
// No library within reach does this: CHOLMOD's supernodal factorization is Cholesky only
// (positive definite), and the libraries that factorize indefinite matrices pivot (MUMPS) or
// are not packaged (see the README).
#pragma once
#include <memory>
#include <vector>

#include "blas_threads.hpp"

namespace nlsolve {

class SupernodalLDLT {
 public:
  // Symbolic analysis of an n x n matrix given by its upper triangle in CSC (column j holds the
  // rows i <= j, the diagonal included), with the elimination tree (parent, -1 for a root) and
  // the entries of each column of L below the diagonal (lnz), as SuiteSparse LDL's symbolic
  // phase computes them.  The order should be a postorder of the tree, so that the supernodes'
  // columns are contiguous.  Returns false, without allocating the panels, when they would take
  // more than max_bytes.
  bool analyse(int n, const std::vector<int>& cp, const std::vector<int>& ci, const std::vector<int>& parent,
               const std::vector<int>& lnz, double max_bytes);
  // Factorizes the matrix with values cx (in the layout of ci); returns the first column whose
  // pivot is zero or not finite, or n when every pivot is usable.  After set_threads(2), the
  // subtrees of the elimination tree that do not depend on each other are factorized by two
  // threads, which also share the large supernodes above them; the result is the same on one
  // thread or two: every entry is computed by the same operations in the same order.
  int factor(const std::vector<double>& cx);
  // Two threads need a BLAS that both may call at once (thread_safe_blas); without one, one thread.
  void set_threads(int threads);
  // Threads the factorization of this analysis runs on: 2 when asked and the work is worth it.
  int threads_used() const { return threads_ == 2 && (!subtrees_[1].empty() || !top_.empty()) ? 2 : 1; }
  // The pivots D of the last factorization.
  const std::vector<double>& pivots() const { return d_; }
  // Solves L D L^T x = b in place (in the analysed order), after a factor() that returned n.
  void solve(double* x) const;
  // Supernodes of the current analysis, and the columns of the widest.
  int supernodes() const { return static_cast<int>(first_.size()) - 1; }
  int widest() const;

 private:
  // Working arrays of one thread: the panel position of each row of the supernode it assembles,
  // and the update's row positions and products.
  struct Scratch {
    std::vector<int> map, relative;
    std::vector<double> scaled, product;
  };
  class Team;
  void schedule_updates(const std::vector<int>& parent_super);
  void partition(const std::vector<int>& parent_super);
  void assemble(int s, const std::vector<double>& cx, Scratch& scratch) const;
  void update(int k, int j0, int j1, double* panel, int rows_s, const int* map, Scratch& scratch);
  void updates(int s, int part, double* panel, const int* map, Scratch& scratch);
  int factor_node(int s, const std::vector<double>& cx, Scratch& scratch);
  int factor_panel(int s, double* panel, Team& team, int me, std::vector<double>& scaled);
  int factor_shared(int s, const std::vector<double>& cx, Team& team, int me);
  int factor_alone(const std::vector<double>& cx);

  int n_ = 0;
  int threads_ = 1;
  const DenseKernels* blas_ = &process_blas();
  std::vector<int> first_;         // supernode s holds columns first_[s] .. first_[s+1]-1
  std::vector<int> super_;         // supernode of each column
  std::vector<int> row_start_;     // rows of s: row_index_[row_start_[s] .. row_start_[s+1]), its
  std::vector<int> row_index_;     //   own columns first, then the rows below them, ascending
  std::vector<long> value_start_;  // panel of s: rows x columns, column-major, at value_start_[s]
  std::vector<int> entry_start_;   // entries of A in the columns of s: entry_[entry_start_[s] ..
  std::vector<int> entry_;         //   entry_start_[s+1]) index cx, entry_offset_ gives their
  std::vector<int> entry_offset_;  //   place in the panel
  // The updates of s, in the order they are subtracted: update_[k] for k in update_start_[s] ..
  // update_start_[s+1], from descendant update_[k] whose rows update_from_[k] .. update_to_[k]
  // (in its own row list) are the columns of s.
  std::vector<int> update_start_, update_, update_from_, update_to_;
  std::vector<char> split_;        // supernodes whose updates and panel two threads share
  std::vector<int> split_column_;  //   and the panel column where the second thread's updates start
  // Who factorizes what: the supernodes of each thread's subtrees (ascending), then the rest
  // (ascending), by the first thread, with both threads on the split ones.
  std::vector<int> subtrees_[2], top_;
  std::unique_ptr<double[]> values_;  // the panels: L below the diagonal, D on it (untouched until factor())
  std::vector<double> d_;          // pivots, by column
  Scratch scratch_[2];
  mutable std::vector<double> solve_below_;  // scratch of solve()
};

}  // namespace nlsolve
