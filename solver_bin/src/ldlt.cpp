// ldlt.cpp - sparse LDL^T with a zero-diagonal-aware AMD order (see ldlt.hpp).
#include "ldlt.hpp"

#include <algorithm>
#include <cmath>

#include <suitesparse/amd.h>

namespace nlsolve {

namespace {
// Passes of symmetric Ruiz equilibration before each factorization.
constexpr int kRuizPasses = 1;
// Re-orderings allowed per matrix pattern after a pivot of a non-zero-diagonal node vanished.
constexpr int kMaxReorders = 20;
}  // namespace

bool SparseLDLT::set_pattern(int n, int nz, const int* row, const int* col) {
  n_ = n;
  row_.resize(nz);
  col_.resize(nz);
  std::vector<int> degree(n, 0);
  for (int k = 0; k < nz; ++k) {
    int r = row[k], c = col[k];
    if (r < 0 || r >= n || c < 0 || c >= n) return false;
    if (r < c) std::swap(r, c);
    row_[k] = r;
    col_[k] = c;
    if (r != c) {
      ++degree[r];
      ++degree[c];
    }
  }
  // symmetric adjacency without duplicates and without the diagonal
  std::vector<int> p(n + 1, 0), fill(n), idx;
  for (int j = 0; j < n; ++j) p[j + 1] = p[j] + degree[j];
  idx.resize(p[n]);
  for (int j = 0; j < n; ++j) fill[j] = p[j];
  for (int k = 0; k < nz; ++k)
    if (row_[k] != col_[k]) {
      idx[fill[col_[k]]++] = row_[k];
      idx[fill[row_[k]]++] = col_[k];
    }
  std::vector<int> mark(n, -1);
  adj_p_.assign(n + 1, 0);
  adj_i_.clear();
  adj_i_.reserve(idx.size());
  for (int j = 0; j < n; ++j) {
    for (int q = p[j]; q < p[j + 1]; ++q)
      if (mark[idx[q]] != j) {
        mark[idx[q]] = j;
        adj_i_.push_back(idx[q]);
      }
    adj_p_[j + 1] = static_cast<int>(adj_i_.size());
  }
  perm_.clear();
  zero_diag_.assign(n, 0);
  reorders_ = 0;
  return true;
}

// AMD order, adjusted for zero-diagonal nodes: such a node is eliminated right after a
// non-zero-diagonal neighbour that no other zero-diagonal node has claimed (its partner).
// Each eliminated prefix then has a perfect matching (partners in pairs, the others on their
// diagonals), so no pivot vanishes structurally; a 1x1 order cannot give every matrix that,
// and a node left without a partner goes last (Ipopt then regularizes and factorizes again).
void SparseLDLT::choose_order(const std::vector<char>& zero_diag) {
  const int n = n_;
  std::vector<int> amd(n);
  double control[AMD_CONTROL], info[AMD_INFO];
  amd_defaults(control);
  if (n > 0 && amd_order(n, adj_p_.data(), adj_i_.data(), amd.data(), control, info) < AMD_OK)
    for (int i = 0; i < n; ++i) amd[i] = i;
  std::vector<char> emitted(n, 0), waiting(n, 0), claimed(n, 0);
  std::vector<std::vector<int>> waiters(n);
  perm_.clear();
  auto free_partner = [&](int v) {
    for (int q = adj_p_[v]; q < adj_p_[v + 1]; ++q) {
      int u = adj_i_[q];
      if (emitted[u] && !zero_diag[u] && !claimed[u]) return u;
    }
    return -1;
  };
  auto emit_with_partner = [&](int u) {
    perm_.push_back(u);
    emitted[u] = 1;
    if (zero_diag[u]) return;
    for (int w : waiters[u])
      if (waiting[w] && !emitted[w]) {
        claimed[u] = 1;
        waiting[w] = 0;
        perm_.push_back(w);
        emitted[w] = 1;
        break;
      }
    waiters[u].clear();
  };
  for (int v : amd) {
    if (emitted[v] || waiting[v]) continue;
    if (!zero_diag[v]) {
      emit_with_partner(v);
      continue;
    }
    int u = free_partner(v);
    if (u >= 0) {
      claimed[u] = 1;
      perm_.push_back(v);
      emitted[v] = 1;
    } else {
      waiting[v] = 1;
      for (int q = adj_p_[v]; q < adj_p_[v + 1]; ++q) waiters[adj_i_[q]].push_back(v);
    }
  }
  for (int v : amd)
    if (!emitted[v]) {
      perm_.push_back(v);
      emitted[v] = 1;
    }
  zero_diag_ = zero_diag;
  symbolic();
}

// Upper triangle of P A P^T with the slot of every pattern entry, the elimination tree and
// the column counts of L (Davis' LDL symbolic phase).
void SparseLDLT::symbolic() {
  const int n = n_;
  const int nz = static_cast<int>(row_.size());
  std::vector<int> iperm(n);
  for (int k = 0; k < n; ++k) iperm[perm_[k]] = k;
  std::vector<int> count(n + 1, 0), order(nz);
  for (int k = 0; k < nz; ++k) ++count[std::max(iperm[row_[k]], iperm[col_[k]]) + 1];
  for (int j = 0; j < n; ++j) count[j + 1] += count[j];
  std::vector<int> next(count.begin(), count.end() - 1);
  for (int k = 0; k < nz; ++k) order[next[std::max(iperm[row_[k]], iperm[col_[k]])]++] = k;
  std::vector<int> mark(n, -1), where(n, 0);
  cp_.assign(n + 1, 0);
  ci_.clear();
  slot_.assign(nz, 0);
  for (int j = 0; j < n; ++j) {
    for (int q = count[j]; q < count[j + 1]; ++q) {
      int k = order[q];
      int i = std::min(iperm[row_[k]], iperm[col_[k]]);
      if (mark[i] != j) {
        mark[i] = j;
        where[i] = static_cast<int>(ci_.size());
        ci_.push_back(i);
      }
      slot_[k] = where[i];
    }
    cp_[j + 1] = static_cast<int>(ci_.size());
  }
  cx_.assign(ci_.size(), 0.0);
  parent_.assign(n, -1);
  std::vector<int> flag(n), lnz(n, 0);
  for (int k = 0; k < n; ++k) {
    flag[k] = k;
    for (int p = cp_[k]; p < cp_[k + 1]; ++p)
      for (int i = ci_[p]; i < k && flag[i] != k; i = parent_[i]) {
        if (parent_[i] == -1) parent_[i] = k;
        ++lnz[i];
        flag[i] = k;
      }
  }
  lp_.assign(n + 1, 0);
  for (int k = 0; k < n; ++k) lp_[k + 1] = lp_[k] + lnz[k];
  li_.assign(lp_[n], 0);
  lx_.assign(lp_[n], 0.0);
  d_.assign(n, 0.0);
  work_.assign(n, 0.0);
  solve_work_.assign(n, 0.0);
}

// Symmetric Ruiz equilibration of P A P^T in place: scale_ holds S with every row of S A S
// of largest magnitude close to 1.  The inertia is unchanged (S A S is congruent to A).
void SparseLDLT::equilibrate() {
  const int n = n_;
  scale_.assign(n, 1.0);
  std::vector<double> rmax(n);
  for (int pass = 0; pass < kRuizPasses; ++pass) {
    std::fill(rmax.begin(), rmax.end(), 0.0);
    for (int j = 0; j < n; ++j)
      for (int p = cp_[j]; p < cp_[j + 1]; ++p) {
        double v = std::fabs(cx_[p]);
        int i = ci_[p];
        rmax[i] = std::max(rmax[i], v);
        rmax[j] = std::max(rmax[j], v);
      }
    for (int i = 0; i < n; ++i) rmax[i] = rmax[i] > 0.0 ? 1.0 / std::sqrt(rmax[i]) : 1.0;
    for (int j = 0; j < n; ++j)
      for (int p = cp_[j]; p < cp_[j + 1]; ++p) cx_[p] *= rmax[ci_[p]] * rmax[j];
    for (int i = 0; i < n; ++i) scale_[i] *= rmax[i];
  }
}

// Davis' up-looking LDL^T numeric phase; stops at the first zero (or non-finite) pivot.
SparseLDLT::Status SparseLDLT::numeric(const double* val, int& bad_node) {
  const int n = n_;
  const int nz = static_cast<int>(row_.size());
  std::fill(cx_.begin(), cx_.end(), 0.0);
  for (int k = 0; k < nz; ++k) cx_[slot_[k]] += val[k];
  equilibrate();
  std::vector<double>& y = work_;
  std::vector<int> flag(n), lnz(n, 0), pattern(n);
  negatives_ = 0;
  for (int k = 0; k < n; ++k) {
    y[k] = 0.0;
    int top = n;
    flag[k] = k;
    for (int p = cp_[k]; p < cp_[k + 1]; ++p) {
      int i = ci_[p];
      y[i] += cx_[p];
      int len = 0;
      for (; flag[i] != k; i = parent_[i]) {
        pattern[len++] = i;
        flag[i] = k;
      }
      while (len > 0) pattern[--top] = pattern[--len];
    }
    double dk = y[k];
    y[k] = 0.0;
    for (; top < n; ++top) {
      int i = pattern[top];
      double yi = y[i];
      y[i] = 0.0;
      int p2 = lp_[i] + lnz[i];
      for (int p = lp_[i]; p < p2; ++p) y[li_[p]] -= lx_[p] * yi;
      double lki = yi / d_[i];
      dk -= lki * yi;
      li_[p2] = k;
      lx_[p2] = lki;
      ++lnz[i];
    }
    if (!(std::fabs(dk) > 0.0) || !std::isfinite(dk)) {
      bad_node = perm_[k];
      rank_ = k;
      return Status::singular;
    }
    d_[k] = dk;
    if (dk < 0) ++negatives_;
  }
  rank_ = n;
  return Status::ok;
}

SparseLDLT::Status SparseLDLT::factor(const double* val) {
  if (perm_.empty()) {
    std::vector<char> zero(n_, 0);
    std::vector<double> diag(n_, 0.0);
    for (size_t k = 0; k < row_.size(); ++k)
      if (row_[k] == col_[k]) diag[row_[k]] += val[k];
    for (int i = 0; i < n_; ++i) zero[i] = diag[i] == 0.0;
    choose_order(zero);
  }
  int bad = -1;
  Status st = numeric(val, bad);
  while (st == Status::singular && !zero_diag_[bad] && reorders_ < kMaxReorders) {
    ++reorders_;
    std::vector<char> zero = zero_diag_;
    zero[bad] = 1;
    choose_order(zero);
    st = numeric(val, bad);
  }
  return st;
}

void SparseLDLT::solve(double* b) const {
  const int n = n_;
  std::vector<double>& x = solve_work_;
  for (int k = 0; k < n; ++k) x[k] = b[perm_[k]] * scale_[k];
  for (int j = 0; j < n; ++j) {
    double xj = x[j];
    if (xj != 0.0)
      for (int p = lp_[j]; p < lp_[j + 1]; ++p) x[li_[p]] -= lx_[p] * xj;
  }
  for (int j = 0; j < n; ++j) x[j] /= d_[j];
  for (int j = n - 1; j >= 0; --j) {
    double xj = x[j];
    for (int p = lp_[j]; p < lp_[j + 1]; ++p) xj -= lx_[p] * x[li_[p]];
    x[j] = xj;
  }
  for (int k = 0; k < n; ++k) b[perm_[k]] = x[k] * scale_[k];
}

}  // namespace nlsolve
