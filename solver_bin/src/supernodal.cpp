// supernodal.cpp - left-looking supernodal LDL^T with static 1x1 pivots (see supernodal.hpp).
#include "supernodal.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <queue>
#include <system_error>
#include <thread>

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

// Work is counted in multiply-adds.  An update costs this much beyond its multiply-adds (the
// row positions, the call).
constexpr double kUpdateCost = 64;
// Factorizations of less work than this keep to one thread: starting the second costs more.
constexpr double kParallelWork = 4e6;
// A supernode above the two threads' subtrees is shared by both from this much work on (its
// updates split by panel columns, its blocked factorization by rows and block columns).
constexpr double kSharedWork = 2e5;
// Cuts of the elimination tree tried when looking for two subtrees of equal work.
constexpr int kMaxCuts = 512;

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
  std::vector<int> child_head(ns, -1), child_next(ns, -1), mark(n, -1), parent_super(ns, -1);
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
      parent_super[s] = p;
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
  std::vector<int>& map = scratch_[0].map;
  map.assign(n, 0);
  entry_.clear();
  entry_.reserve(cp[n]);
  entry_offset_.clear();
  entry_offset_.reserve(cp[n]);
  entry_start_.assign(1, 0);
  for (int s = 0; s < ns; ++s) {
    const int rows = row_start_[s + 1] - row_start_[s];
    for (int k = 0; k < rows; ++k) map[row_index_[row_start_[s] + k]] = k;
    for (int c = first_[s]; c < first_[s + 1]; ++c)
      for (int q = lower_p[c]; q < lower_p[c + 1]; ++q) {
        entry_.push_back(lower_pos[q]);
        entry_offset_.push_back(map[lower_row[q]] + (c - first_[s]) * rows);
      }
    entry_start_.push_back(static_cast<int>(entry_.size()));
  }
  values_.reset(new double[value_start_.back()]);   // each panel is zeroed when it is assembled
  d_.assign(n, 0.0);
  scratch_[1].map.assign(n, 0);
  schedule_updates(parent_super);
  partition(parent_super);
  return true;
}

void SupernodalLDLT::set_threads(int threads) {
  const DenseKernels* safe = threads >= 2 ? thread_safe_blas() : nullptr;
  threads_ = safe ? 2 : 1;
  blas_ = safe ? safe : &process_blas();
}

int SupernodalLDLT::widest() const {
  int widest = 0;
  for (size_t s = 0; s + 1 < first_.size(); ++s) widest = std::max(widest, first_[s + 1] - first_[s]);
  return widest;
}

// The updates every supernode receives, in the order the left-looking sweep meets them: each
// supernode, once factorized, waits in a list for the supernode of its next row below, which
// takes it, subtracts the rows that are its columns and passes it on to the supernode of the
// row after those.
void SupernodalLDLT::schedule_updates(const std::vector<int>& parent_super) {
  const int ns = supernodes();
  std::vector<int> head(ns, -1), next(ns, -1), cursor(ns, 0);
  update_start_.assign(1, 0);
  update_.clear();
  update_from_.clear();
  update_to_.clear();
  for (int s = 0; s < ns; ++s) {
    const int last_s = first_[s + 1] - 1;
    for (int d = head[s], after; d >= 0; d = after) {
      after = next[d];
      const int rows_d = row_start_[d + 1] - row_start_[d];
      const int* row = row_index_.data() + row_start_[d];
      int q = cursor[d];
      while (q < rows_d && row[q] <= last_s) ++q;
      update_.push_back(d);
      update_from_.push_back(cursor[d]);
      update_to_.push_back(q);
      cursor[d] = q;
      if (q < rows_d) {
        const int t = super_[row[q]];
        next[d] = head[t];
        head[t] = d;
      }
    }
    update_start_.push_back(static_cast<int>(update_.size()));
    const int width = first_[s + 1] - first_[s], rows = row_start_[s + 1] - row_start_[s];
    if (rows > width) {
      cursor[s] = width;
      const int t = super_[row_index_[row_start_[s] + width]];
      next[s] = head[t];
      head[t] = s;
    }
  }
}

// Which supernodes each thread factorizes (Geist and Ng's subtree-to-thread mapping): starting
// from the roots, the heaviest subtree is cut (its root joins the top part, its children become
// subtrees) until the subtrees, dealt to two threads heaviest first, balance best against the
// work left at the top, which the two threads share supernode by supernode where it is large.
void SupernodalLDLT::partition(const std::vector<int>& parent_super) {
  const int ns = supernodes();
  std::vector<double> work(ns, 0.0), subtree(ns, 0.0);
  for (int s = 0; s < ns; ++s) {
    const double width = first_[s + 1] - first_[s], rows = row_start_[s + 1] - row_start_[s];
    work[s] = (rows - width) * width * width / 2 + width * width * width / 6 + (entry_start_[s + 1] - entry_start_[s]);
    for (int k = update_start_[s]; k < update_start_[s + 1]; ++k) {
      const int d = update_[k];
      const double k1 = update_to_[k] - update_from_[k], k2 = row_start_[d + 1] - row_start_[d] - update_from_[k];
      work[s] += k1 * k2 * (first_[d + 1] - first_[d]) + kUpdateCost;
    }
  }
  double total = 0.0;
  for (int s = 0; s < ns; ++s) {
    subtree[s] += work[s];
    if (parent_super[s] >= 0) subtree[parent_super[s]] += subtree[s];
    else total += subtree[s];
  }
  for (auto& list : subtrees_) list.clear();
  top_.clear();
  split_.assign(ns, 0);
  split_column_.assign(ns, 0);
  if (total < kParallelWork) return;

  std::vector<std::vector<int>> children(ns);
  std::vector<int> roots;
  for (int s = 0; s < ns; ++s) (parent_super[s] >= 0 ? children[parent_super[s]] : roots).push_back(s);
  const auto heavier = [&](int a, int b) { return subtree[a] != subtree[b] ? subtree[a] > subtree[b] : a < b; };
  const auto lighter = [&](int a, int b) { return heavier(b, a); };
  std::priority_queue<int, std::vector<int>, decltype(lighter)> frontier(lighter, roots);
  std::vector<int> cut;
  double top = 0.0, below = total, best = total;
  size_t best_cuts = 0;
  for (int step = 0; step <= kMaxCuts && !frontier.empty(); ++step) {
    // the two threads' share of the subtrees: half their work, unless the heaviest is more
    const int h = frontier.top();
    const double span = top + std::max(below / 2, subtree[h]);
    if (span < best) {
      best = span;
      best_cuts = cut.size();
    }
    frontier.pop();
    cut.push_back(h);
    top += work[h] >= kSharedWork ? work[h] / 2 : work[h];
    below -= work[h];
    for (int c : children[h]) frontier.push(c);
  }
  if (best_cuts == 0 && best >= total) return;
  std::vector<int> owner(ns, -1);   // 0, 1: a thread's subtree; 2: the top
  for (size_t k = 0; k < best_cuts; ++k) owner[cut[k]] = 2;
  std::vector<int> tops;
  for (int s : roots)
    if (owner[s] != 2) tops.push_back(s);
  for (size_t k = 0; k < best_cuts; ++k)
    for (int c : children[cut[k]])
      if (owner[c] != 2) tops.push_back(c);
  std::sort(tops.begin(), tops.end(), heavier);   // dealt heaviest first, each to the lighter thread
  double load[2] = {0.0, 0.0};
  for (int s : tops) {
    const int bin = load[1] < load[0] ? 1 : 0;
    load[bin] += subtree[s];
    owner[s] = bin;
  }
  for (int s = ns - 1; s >= 0; --s)
    if (owner[s] < 0) owner[s] = owner[parent_super[s]];
  for (int s = 0; s < ns; ++s) {
    if (owner[s] < 2) {
      subtrees_[owner[s]].push_back(s);
      continue;
    }
    top_.push_back(s);
    if (work[s] < kSharedWork) continue;
    // the second thread's updates start at the panel column that halves the rows below the columns
    split_[s] = 1;
    const long width = first_[s + 1] - first_[s], rows = row_start_[s + 1] - row_start_[s];
    const double half = (static_cast<double>(width) * rows - width * (width - 1) / 2.0) / 2;
    double sum = 0.0;
    int c = 0;
    while (c < width && sum + (rows - c) <= half) sum += rows - c++;
    split_column_[s] = c;
  }
}

// Zeroes the panel of s and adds its columns of A; the thread's map then gives the panel row of
// each row of s.
void SupernodalLDLT::assemble(int s, const std::vector<double>& cx, Scratch& scratch) const {
  const int width = first_[s + 1] - first_[s], rows = row_start_[s + 1] - row_start_[s];
  for (int k = 0; k < rows; ++k) scratch.map[row_index_[row_start_[s] + k]] = k;
  double* panel = values_.get() + value_start_[s];
  std::fill(panel, panel + static_cast<long>(rows) * width, 0.0);
  for (int k = entry_start_[s]; k < entry_start_[s + 1]; ++k) panel[entry_offset_[k]] += cx[entry_[k]];
}

// Subtracts from the panel of s the columns j0 .. j1 of update k: rows R of its descendant d from
// update_from_[k] on, of which the first k1 are columns of s, give (L_d D_d L_d^T)[R, R[j0..j1)].
// The panel rows come from map, that of the thread that assembled s.
void SupernodalLDLT::update(int k, int j0, int j1, double* panel, int rows_s, const int* map, Scratch& scratch) {
  const int d = update_[k], p = update_from_[k];
  const int rows_d = row_start_[d + 1] - row_start_[d], width_d = first_[d + 1] - first_[d];
  const int* row = row_index_.data() + row_start_[d];
  const double* l = values_.get() + value_start_[d];
  const double* dd = d_.data() + first_[d];
  const int k2 = rows_d - p;
  scratch.relative.resize(k2);
  for (int ii = j0; ii < k2; ++ii) scratch.relative[ii] = map[row[p + ii]];
  const int* rel = scratch.relative.data();
  if (static_cast<long>(j1 - j0) * (k2 - j0) * width_d < kGemmMin) {
    // column jj of the update, accumulated over d's columns in contiguous sweeps
    scratch.product.resize(k2);
    double* c = scratch.product.data();
    for (int jj = j0; jj < j1; ++jj) {
      std::fill(c + jj, c + k2, 0.0);
      for (int t = 0; t < width_d; ++t) {
        const double* lt = l + p + static_cast<long>(t) * rows_d;
        const double w = lt[jj] * dd[t];
        for (int ii = jj; ii < k2; ++ii) c[ii] += lt[ii] * w;
      }
      double* col = panel + static_cast<long>(rel[jj]) * rows_s;
      for (int ii = jj; ii < k2; ++ii) col[rel[ii]] -= c[ii];
    }
    return;
  }
  // W = L_d[R[j0..j1), :] D_d, then C = L_d[R[j0..), :] W^T by one dgemm, scattered into the panel
  const int m = k2 - j0, w = j1 - j0;
  scratch.scaled.resize(static_cast<size_t>(w) * width_d);
  for (int t = 0; t < width_d; ++t)
    for (int jj = 0; jj < w; ++jj)
      scratch.scaled[jj + static_cast<size_t>(t) * w] = l[p + j0 + jj + static_cast<long>(t) * rows_d] * dd[t];
  scratch.product.resize(static_cast<size_t>(m) * w);
  blas_->dgemm(CblasColMajor, CblasNoTrans, CblasTrans, m, w, width_d, 1.0, l + p + j0, rows_d,
              scratch.scaled.data(), w, 0.0, scratch.product.data(), m);
  for (int jj = j0; jj < j1; ++jj) {
    double* col = panel + static_cast<long>(rel[jj]) * rows_s;
    const double* c = scratch.product.data() + static_cast<size_t>(jj - j0) * m - j0;
    for (int ii = jj; ii < k2; ++ii) col[rel[ii]] -= c[ii];
  }
}

// The updates of s into its panel: all of them, or for a shared supernode the columns of one
// part (0: the panel columns before split_column_, 1: the rest).
void SupernodalLDLT::updates(int s, int part, double* panel, const int* map, Scratch& scratch) {
  const int rows_s = row_start_[s + 1] - row_start_[s];
  for (int k = update_start_[s]; k < update_start_[s + 1]; ++k) {
    const int d = update_[k], p = update_from_[k], k1 = update_to_[k] - p;
    int j0 = 0, j1 = k1;
    if (part >= 0) {
      const int* row = row_index_.data() + row_start_[d] + p;
      const int cut = static_cast<int>(std::lower_bound(row, row + k1, first_[s] + split_column_[s]) - row);
      (part == 0 ? j1 : j0) = cut;
    }
    if (j0 < j1) update(k, j0, j1, panel, rows_s, map, scratch);
  }
}

// The two threads of a factorization: a barrier, and the first column whose pivot failed (n
// while none has), which only decreases.
class SupernodalLDLT::Team {
 public:
  Team(int threads, int n) : threads_(threads), bad_(n) {}
  int threads() const { return threads_; }
  // Both threads wait here until the other arrives (a no-op for one thread).
  void meet() {
    if (threads_ < 2) return;
    const int round = round_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) == 1) {
      arrived_.store(0, std::memory_order_relaxed);
      round_.fetch_add(1, std::memory_order_release);
      return;
    }
    for (int spins = 0; round_.load(std::memory_order_acquire) == round; ++spins)
      if (spins > 256) std::this_thread::yield();
  }
  int bad() const { return bad_.load(std::memory_order_acquire); }
  void failed(int column) {
    int now = bad_.load(std::memory_order_relaxed);
    while (column < now && !bad_.compare_exchange_weak(now, column, std::memory_order_acq_rel)) {
    }
  }

 private:
  const int threads_;
  std::atomic<int> bad_;
  std::atomic<int> arrived_{0}, round_{0};
};

// One supernode by one thread: assembly, updates, panel.  Returns the column of its first zero
// or non-finite pivot, or -1.
int SupernodalLDLT::factor_node(int s, const std::vector<double>& cx, Scratch& scratch) {
  assemble(s, cx, scratch);
  double* panel = values_.get() + value_start_[s];
  updates(s, -1, panel, scratch.map.data(), scratch);
  Team alone(1, n_);
  const int bad = factor_panel(s, panel, alone, 0, scratch.scaled);
  return bad >= 0 ? first_[s] + bad : -1;
}

// LDL^T of the panel of s without pivoting, kBlock columns at a time, by thread me of team (with
// one thread, that thread does every part in turn).  The first thread factorizes a block's
// diagonal part by rank-1 updates; when many rows lie below it, those rows are then found by a
// triangular solve (they hold L D until scaled), else the rank-1 updates run down the whole
// height.  The rows below are taken in one part, or in two for a shared supernode.  The rest of
// the panel is then updated by products, one block column at a time (which leaves only the
// block-diagonal corners of the upper triangle computed in vain), the threads taking turns.
// scaled holds W = (L D)[rows of the rest, block], shared by the threads.  Returns the panel column
// of the first zero or non-finite pivot, or -1 (for every thread of the team).
int SupernodalLDLT::factor_panel(int s, double* panel, Team& team, int me, std::vector<double>& scaled) {
  const int f = first_[s], width = first_[s + 1] - f, rows = row_start_[s + 1] - row_start_[s];
  const bool alone = team.threads() < 2;
  const int parts = split_[s] ? 2 : 1;
  for (int k0 = 0; k0 < width; k0 += kBlock) {
    const int kb = std::min(kBlock, width - k0), end = k0 + kb, rest = width - end;
    const bool tall = rows - end >= kTall;
    const int limit = tall ? end : rows;
    if (me == 0) {
      for (int j = k0; j < end; ++j) {
        double* cj = panel + static_cast<long>(j) * rows;
        const double dj = cj[j];
        if (dj == 0.0 || !std::isfinite(dj)) {
          team.failed(f + j);
          break;
        }
        d_[f + j] = dj;
        for (int c = j + 1; c < end; ++c) {
          const double t = cj[c] / dj;
          double* cc = panel + static_cast<long>(c) * rows;
          for (int i = c; i < limit; ++i) cc[i] -= cj[i] * t;
        }
        for (int i = j + 1; i < limit; ++i) cj[i] /= dj;
      }
      scaled.resize(static_cast<size_t>(rest) * kb);
    }
    team.meet();
    if (team.bad() < f + width) return team.bad() - f;
    double* below = panel + end + static_cast<long>(k0) * rows;
    const int height = rows - end, cut = parts == 2 ? height / 2 : height;
    for (int part = 0; part < parts; ++part) {
      if (!alone && part != me) continue;
      const int r0 = part == 0 ? 0 : cut, r1 = part == 0 ? cut : height;
      if (r0 == r1) continue;
      if (tall)
        blas_->dtrsm(CblasColMajor, CblasRight, CblasLower, CblasTrans, CblasUnit, r1 - r0, kb, 1.0,
                     panel + k0 + static_cast<long>(k0) * rows, rows, below + r0, rows);
      for (int t = 0; t < kb; ++t) {
        const double dt = tall ? 1.0 : d_[f + k0 + t];
        for (int r = r0; r < std::min(r1, rest); ++r)
          scaled[r + static_cast<size_t>(t) * rest] = below[r + static_cast<long>(t) * rows] * dt;
      }
      if (tall)
        for (int t = 0; t < kb; ++t) {
          const double dt = d_[f + k0 + t];
          for (int i = r0; i < r1; ++i) below[i + static_cast<long>(t) * rows] /= dt;
        }
    }
    team.meet();
    int turn = 0;
    for (int c0 = end; c0 < width; c0 += kBlock, ++turn) {
      if (!alone && turn % 2 != me) continue;
      const int cw = std::min(kBlock, width - c0);
      blas_->dgemm(CblasColMajor, CblasNoTrans, CblasTrans, rows - c0, cw, kb, -1.0,
                   panel + c0 + static_cast<long>(k0) * rows, rows, scaled.data() + (c0 - end), rest, 1.0,
                   panel + c0 + static_cast<long>(c0) * rows, rows);
    }
    team.meet();
  }
  return -1;
}

// A shared supernode, by thread me of the team (with one thread, that thread does both parts in
// turn): the first thread assembles the panel, each thread subtracts the updates of its columns,
// then both factorize the panel.  Returns the column of its first failed pivot, or -1 (for every
// thread of the team).
int SupernodalLDLT::factor_shared(int s, const std::vector<double>& cx, Team& team, int me) {
  const bool alone = team.threads() < 2;
  double* panel = values_.get() + value_start_[s];
  if (me == 0) assemble(s, cx, scratch_[0]);
  team.meet();
  for (int part = 0; part < 2; ++part)
    if (alone || part == me) updates(s, part, panel, scratch_[0].map.data(), scratch_[me]);
  team.meet();
  return factor_panel(s, panel, team, me, scratch_[0].scaled);
}

// Every supernode in order, on the calling thread.
int SupernodalLDLT::factor_alone(const std::vector<double>& cx) {
  Team team(1, n_);
  for (int s = 0; s < supernodes(); ++s) {
    const int bad = split_[s] ? factor_shared(s, cx, team, 0) : factor_node(s, cx, scratch_[0]);
    if (bad >= 0) return split_[s] ? first_[s] + bad : bad;
  }
  return n_;
}

int SupernodalLDLT::factor(const std::vector<double>& cx) {
  if (threads_used() < 2) return factor_alone(cx);
  Team team(2, n_);
  const auto run = [&](int me) {
    for (int s : subtrees_[me]) {
      if (first_[s] > team.bad()) break;
      const int bad = factor_node(s, cx, scratch_[me]);
      if (bad >= 0) {
        team.failed(bad);
        break;
      }
    }
    team.meet();
    for (int s : top_) {
      if (split_[s]) {
        team.meet();
        if (first_[s] > team.bad()) break;
        if (factor_shared(s, cx, team, me) >= 0) break;
      } else if (me == 0 && first_[s] < team.bad()) {
        const int bad = factor_node(s, cx, scratch_[0]);
        if (bad >= 0) team.failed(bad);
      }
    }
  };
  std::thread second;
  try {
    second = std::thread(run, 1);
  } catch (const std::system_error&) {   // no thread to be had (a thread limit, no memory for its stack)
    return factor_alone(cx);
  }
  run(0);
  second.join();
  return team.bad();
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
    blas_->dtrsv(CblasColMajor, CblasLower, CblasNoTrans, CblasUnit, width, panel, rows, x + f, 1);
    if (rows == width) continue;
    below.resize(rows - width);
    blas_->dgemv(CblasColMajor, CblasNoTrans, rows - width, width, 1.0, panel + width, rows, x + f, 1, 0.0,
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
      blas_->dgemv(CblasColMajor, CblasTrans, rows - width, width, -1.0, panel + width, rows, below.data(), 1, 1.0,
                  x + f, 1);
    }
    blas_->dtrsv(CblasColMajor, CblasLower, CblasTrans, CblasUnit, width, panel, rows, x + f, 1);
  }
}

}  // namespace nlsolve
