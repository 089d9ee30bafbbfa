// supernodal.cpp - left-looking supernodal LDL^T with static 1x1 pivots (see supernodal.hpp).
#include "supernodal.hpp"

#include <algorithm>
#include <cmath>

#include <cblas.h>

namespace nlsolve {

namespace {
// Columns of a panel factorized together before the rest of the panel is updated by one product.
constexpr int kBlock = 32;
// Updates of fewer multiply-adds than this are done by loops: a dgemm call costs about as much.
constexpr long kGemmMin = 4096;

// Rows below a block from which they are found by a triangular solve rather than rank-1 updates.
constexpr int kTall = 32;
// Panels at least this wide are solved by dtrsv and dgemv.
constexpr int kSolveBlas = 16;

// Relaxed amalgamation: a supernode joins its parent while the explicit zeros this creates stay
// below a fraction of the merged panel's entries that shrinks as the panel widens (CHOLMOD's rule,
// with smaller fractions: its own let the explicit zeros of KKT panels cost more than they save).
bool worth_merging(long width, long zeros, long entries) {
  if (width <= 16) return zeros < 0.3 * entries;
  if (width <= 48) return zeros < 0.1 * entries;
  return zeros < 0.05 * entries;
}
}  // namespace

bool SupernodalLDLT::analyse(int n, const std::vector<int>& cp, const std::vector<int>& ci,
                             const std::vector<int>& parent, const std::vector<int>& lnz, double max_bytes) {
  n_ = n;
  // Fundamental supernodes: column j continues the supernode of j-1 when j is the parent of j-1
  // and has one entry fewer (then column j-1's pattern is j's with j added).
  std::vector<int> fundamental;
  for (int j = 0; j < n; ++j)
    if (j == 0 || parent[j - 1] != j || lnz[j - 1] != lnz[j] + 1) fundamental.push_back(j);
  fundamental.push_back(n);
  // Amalgamation, from the top of the tree down: a supernode merges into the group right after it
  // when its last column's parent lies in that group (the merged pattern is then the group's).
  std::vector<int> starts;
  int group_first = n, group_last = n - 1;
  long group_actual = 0;
  for (int f = static_cast<int>(fundamental.size()) - 2; f >= 0; --f) {
    const int a = fundamental[f], b = fundamental[f + 1] - 1;
    long actual = 0;
    for (int c = a; c <= b; ++c) actual += lnz[c] + 1;
    if (group_first < n && parent[b] >= group_first && parent[b] <= group_last) {
      const long width = group_last - a + 1, rows = width + lnz[group_last];
      const long entries = width * rows - width * (width - 1) / 2;
      if (worth_merging(width, entries - actual - group_actual, entries)) {
        group_first = a;
        group_actual += actual;
        continue;
      }
    }
    if (group_first < n) starts.push_back(group_first);
    group_first = a;
    group_last = b;
    group_actual = actual;
  }
  if (group_first < n) starts.push_back(group_first);
  std::reverse(starts.begin(), starts.end());
  first_ = starts;
  first_.push_back(n);
  const int ns = static_cast<int>(first_.size()) - 1;
  super_.assign(n, 0);
  for (int s = 0; s < ns; ++s) std::fill(super_.begin() + first_[s], super_.begin() + first_[s + 1], s);

  // The lower triangle by columns: column i lists (row j, position in cx) of each entry (j, i).
  std::vector<int> lower_p(n + 1, 0), lower_row(cp[n]), lower_pos(cp[n]);
  for (int q = 0; q < cp[n]; ++q) ++lower_p[ci[q] + 1];
  for (int i = 0; i < n; ++i) lower_p[i + 1] += lower_p[i];
  std::vector<int> fill(lower_p.begin(), lower_p.end() - 1);
  for (int j = 0; j < n; ++j)
    for (int q = cp[j]; q < cp[j + 1]; ++q) {
      lower_row[fill[ci[q]]] = j;
      lower_pos[fill[ci[q]]++] = q;
    }

  // Rows of each supernode: its columns, then the rows below them in A's columns and in its
  // children's patterns (a child's rows below its own columns are all at least its parent).
  std::vector<int> child_head(ns, -1), child_next(ns, -1), mark(n, -1);
  row_start_.assign(1, 0);
  row_index_.clear();
  for (int s = 0; s < ns; ++s) {
    const int f = first_[s], l = first_[s + 1] - 1;
    for (int c = f; c <= l; ++c) {
      row_index_.push_back(c);
      mark[c] = s;
    }
    const size_t below = row_index_.size();
    for (int c = f; c <= l; ++c)
      for (int q = lower_p[c]; q < lower_p[c + 1]; ++q)
        if (mark[lower_row[q]] != s) {
          mark[lower_row[q]] = s;
          row_index_.push_back(lower_row[q]);
        }
    for (int t = child_head[s]; t >= 0; t = child_next[t])
      for (int k = row_start_[t] + (first_[t + 1] - first_[t]); k < row_start_[t + 1]; ++k)
        if (mark[row_index_[k]] != s) {
          mark[row_index_[k]] = s;
          row_index_.push_back(row_index_[k]);
        }
    std::sort(row_index_.begin() + below, row_index_.end());
    row_start_.push_back(static_cast<int>(row_index_.size()));
    if (parent[l] >= 0) {
      const int p = super_[parent[l]];
      child_next[s] = child_head[p];
      child_head[p] = s;
    }
  }

  // Panels and the position of every entry of A in them.
  value_start_.assign(1, 0);
  for (int s = 0; s < ns; ++s)
    value_start_.push_back(value_start_[s] + static_cast<long>(row_start_[s + 1] - row_start_[s]) *
                                                 (first_[s + 1] - first_[s]));
  if (static_cast<double>(value_start_.back()) * sizeof(double) > max_bytes) {
    values_.reset();
    return false;
  }
  map_.assign(n, 0);
  entry_.clear();
  entry_.reserve(cp[n]);
  entry_offset_.clear();
  entry_offset_.reserve(cp[n]);
  entry_start_.assign(1, 0);
  for (int s = 0; s < ns; ++s) {
    const int rows = row_start_[s + 1] - row_start_[s];
    for (int k = 0; k < rows; ++k) map_[row_index_[row_start_[s] + k]] = k;
    for (int c = first_[s]; c < first_[s + 1]; ++c)
      for (int q = lower_p[c]; q < lower_p[c + 1]; ++q) {
        entry_.push_back(lower_pos[q]);
        entry_offset_.push_back(map_[lower_row[q]] + (c - first_[s]) * rows);
      }
    entry_start_.push_back(static_cast<int>(entry_.size()));
  }
  values_.reset(new double[value_start_.back()]);   // each panel is zeroed when it is assembled
  d_.assign(n, 0.0);
  head_.assign(ns, -1);
  next_.assign(ns, -1);
  cursor_.assign(ns, 0);
  return true;
}

int SupernodalLDLT::widest() const {
  int widest = 0;
  for (size_t s = 0; s + 1 < first_.size(); ++s) widest = std::max(widest, first_[s + 1] - first_[s]);
  return widest;
}

// Subtracts from the panel of s the update of descendant d: rows R of d from its cursor on, of
// which the first k1 are columns of s, give (L_d D_d L_d^T)[R, R[0..k1)].  Then d waits for the
// supernode of its next row, if it has one.
void SupernodalLDLT::update(int d, int s, double* panel, int rows_s) {
  const int rows_d = row_start_[d + 1] - row_start_[d], width_d = first_[d + 1] - first_[d];
  const int* row = row_index_.data() + row_start_[d];
  const double* l = values_.get() + value_start_[d];
  const double* dd = d_.data() + first_[d];
  const int p = cursor_[d], last_s = first_[s + 1] - 1;
  int q = p;
  while (q < rows_d && row[q] <= last_s) ++q;
  const int k1 = q - p, k2 = rows_d - p;
  relative_.resize(k2);
  for (int ii = 0; ii < k2; ++ii) relative_[ii] = map_[row[p + ii]];
  const int* rel = relative_.data();
  if (static_cast<long>(k1) * k2 * width_d < kGemmMin) {
    // column jj of the update, accumulated over d's columns in contiguous sweeps
    product_.resize(k2);
    double* c = product_.data();
    for (int jj = 0; jj < k1; ++jj) {
      std::fill(c + jj, c + k2, 0.0);
      for (int t = 0; t < width_d; ++t) {
        const double* lt = l + p + static_cast<long>(t) * rows_d;
        const double w = lt[jj] * dd[t];
        for (int ii = jj; ii < k2; ++ii) c[ii] += lt[ii] * w;
      }
      double* col = panel + static_cast<long>(rel[jj]) * rows_s;
      for (int ii = jj; ii < k2; ++ii) col[rel[ii]] -= c[ii];
    }
  } else {
    // W = L_d[R[0..k1), :] D_d, then C = L_d[R, :] W^T by one dgemm, scattered into the panel
    scaled_.resize(static_cast<size_t>(k1) * width_d);
    for (int t = 0; t < width_d; ++t)
      for (int jj = 0; jj < k1; ++jj)
        scaled_[jj + static_cast<size_t>(t) * k1] = l[p + jj + static_cast<long>(t) * rows_d] * dd[t];
    product_.resize(static_cast<size_t>(k2) * k1);
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasTrans, k2, k1, width_d, 1.0, l + p, rows_d, scaled_.data(), k1,
                0.0, product_.data(), k2);
    for (int jj = 0; jj < k1; ++jj) {
      double* col = panel + static_cast<long>(rel[jj]) * rows_s;
      const double* c = product_.data() + static_cast<size_t>(jj) * k2;
      for (int ii = jj; ii < k2; ++ii) col[rel[ii]] -= c[ii];
    }
  }
  cursor_[d] = q;
  if (q < rows_d) {
    const int t = super_[row[q]];
    next_[d] = head_[t];
    head_[t] = d;
  }
}

// LDL^T of the panel of s without pivoting, kBlock columns at a time.  A block's diagonal part is
// factorized by rank-1 updates; when many rows lie below it, those rows are then found by one
// triangular solve (they hold L D until scaled), else the rank-1 updates run down the whole
// height.  The rest of the panel is then updated by products, one block column at a time (which
// leaves only the block-diagonal corners of the upper triangle computed in vain).  Returns the
// panel column of the first zero or non-finite pivot, or -1.
int SupernodalLDLT::factor_panel(int s, double* panel) {
  const int f = first_[s], width = first_[s + 1] - f, rows = row_start_[s + 1] - row_start_[s];
  for (int k0 = 0; k0 < width; k0 += kBlock) {
    const int kb = std::min(kBlock, width - k0), end = k0 + kb, rest = width - end;
    const bool tall = rows - end >= kTall;
    const int limit = tall ? end : rows;
    for (int j = k0; j < end; ++j) {
      double* cj = panel + static_cast<long>(j) * rows;
      const double dj = cj[j];
      if (dj == 0.0 || !std::isfinite(dj)) return j;
      d_[f + j] = dj;
      for (int c = j + 1; c < end; ++c) {
        const double t = cj[c] / dj;
        double* cc = panel + static_cast<long>(c) * rows;
        for (int i = c; i < limit; ++i) cc[i] -= cj[i] * t;
      }
      for (int i = j + 1; i < limit; ++i) cj[i] /= dj;
    }
    double* below = panel + end + static_cast<long>(k0) * rows;
    if (tall)
      cblas_dtrsm(CblasColMajor, CblasRight, CblasLower, CblasTrans, CblasUnit, rows - end, kb, 1.0,
                  panel + k0 + static_cast<long>(k0) * rows, rows, below, rows);
    // W = (L D)[rows of the rest, block]
    scaled_.resize(static_cast<size_t>(rest) * kb);
    for (int t = 0; t < kb; ++t) {
      const double dt = tall ? 1.0 : d_[f + k0 + t];
      for (int r = 0; r < rest; ++r) scaled_[r + static_cast<size_t>(t) * rest] = below[r + static_cast<long>(t) * rows] * dt;
    }
    if (tall)
      for (int t = 0; t < kb; ++t) {
        const double dt = d_[f + k0 + t];
        for (int i = 0; i < rows - end; ++i) below[i + static_cast<long>(t) * rows] /= dt;
      }
    for (int c0 = end; c0 < width; c0 += kBlock) {
      const int cw = std::min(kBlock, width - c0);
      cblas_dgemm(CblasColMajor, CblasNoTrans, CblasTrans, rows - c0, cw, kb, -1.0,
                  panel + c0 + static_cast<long>(k0) * rows, rows, scaled_.data() + (c0 - end), rest, 1.0,
                  panel + c0 + static_cast<long>(c0) * rows, rows);
    }
  }
  return -1;
}

int SupernodalLDLT::factor(const std::vector<double>& cx) {
  const int ns = static_cast<int>(first_.size()) - 1;
  std::fill(head_.begin(), head_.end(), -1);
  for (int s = 0; s < ns; ++s) {
    const int width = first_[s + 1] - first_[s], rows = row_start_[s + 1] - row_start_[s];
    for (int k = 0; k < rows; ++k) map_[row_index_[row_start_[s] + k]] = k;
    double* panel = values_.get() + value_start_[s];
    std::fill(panel, panel + static_cast<long>(rows) * width, 0.0);
    for (int k = entry_start_[s]; k < entry_start_[s + 1]; ++k) panel[entry_offset_[k]] += cx[entry_[k]];
    for (int d = head_[s], after; d >= 0; d = after) {
      after = next_[d];
      update(d, s, panel, rows);
    }
    head_[s] = -1;
    const int bad = factor_panel(s, panel);
    if (bad >= 0) return first_[s] + bad;
    if (rows > width) {
      cursor_[s] = width;
      const int t = super_[row_index_[row_start_[s] + width]];
      next_[s] = head_[t];
      head_[t] = s;
    }
  }
  return n_;
}

// L y = b, y := D^-1 y, then L^T x = y, a panel at a time: its triangle in place, its rows below
// by a product gathered from or scattered to x.  Narrow panels are done column by column, where a
// BLAS call would cost more than the arithmetic.
void SupernodalLDLT::solve(double* x) const {
  const int ns = static_cast<int>(first_.size()) - 1;
  std::vector<double>& below = solve_below_;
  for (int s = 0; s < ns; ++s) {
    const int f = first_[s], width = first_[s + 1] - f, rows = row_start_[s + 1] - row_start_[s];
    const int* row = row_index_.data() + row_start_[s];
    const double* panel = values_.get() + value_start_[s];
    if (width < kSolveBlas) {
      for (int j = 0; j < width; ++j) {
        const double xj = x[f + j];
        if (xj == 0.0) continue;
        const double* col = panel + static_cast<long>(j) * rows;
        for (int i = j + 1; i < rows; ++i) x[row[i]] -= col[i] * xj;
      }
      continue;
    }
    cblas_dtrsv(CblasColMajor, CblasLower, CblasNoTrans, CblasUnit, width, panel, rows, x + f, 1);
    if (rows == width) continue;
    below.resize(rows - width);
    cblas_dgemv(CblasColMajor, CblasNoTrans, rows - width, width, 1.0, panel + width, rows, x + f, 1, 0.0,
                below.data(), 1);
    for (int i = width; i < rows; ++i) x[row[i]] -= below[i - width];
  }
  for (int j = 0; j < n_; ++j) x[j] /= d_[j];
  for (int s = ns - 1; s >= 0; --s) {
    const int f = first_[s], width = first_[s + 1] - f, rows = row_start_[s + 1] - row_start_[s];
    const int* row = row_index_.data() + row_start_[s];
    const double* panel = values_.get() + value_start_[s];
    if (width < kSolveBlas) {
      for (int j = width - 1; j >= 0; --j) {
        const double* col = panel + static_cast<long>(j) * rows;
        double sum = x[f + j];
        for (int i = j + 1; i < rows; ++i) sum -= col[i] * x[row[i]];
        x[f + j] = sum;
      }
      continue;
    }
    if (rows > width) {
      below.resize(rows - width);
      for (int i = width; i < rows; ++i) below[i - width] = x[row[i]];
      cblas_dgemv(CblasColMajor, CblasTrans, rows - width, width, -1.0, panel + width, rows, below.data(), 1, 1.0,
                  x + f, 1);
    }
    cblas_dtrsv(CblasColMajor, CblasLower, CblasTrans, CblasUnit, width, panel, rows, x + f, 1);
  }
}

}  // namespace nlsolve
