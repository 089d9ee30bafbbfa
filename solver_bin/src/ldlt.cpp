// ldlt.cpp - sparse LDL^T with a zero-diagonal-aware AMD or METIS order (see ldlt.hpp).
#include "ldlt.hpp"
#include "stopwatch.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <memory>

#include <metis.h>
#include <suitesparse/amd.h>
#include <suitesparse/cs.h>
extern "C" {
#include <suitesparse/ldl.h>
}

namespace nlsolve {

namespace {
// Passes of symmetric Ruiz equilibration before each factorization.
constexpr int kRuizPasses = 1;
// Re-orderings allowed per matrix pattern after a pivot of a non-zero-diagonal node vanished, fewer
// for large patterns: there an order costs about two factorizations, and in the KKT systems of many
// vehicles a re-order tends to move the zero pivot to another node rather than remove it. Large
// patterns are also ordered again when their zero diagonals halve (factor()).
constexpr int kMaxReorders = 20;
constexpr int kMaxReordersLarge = 2;
constexpr int kLargeRows = 20000;
// A first order of a large pattern with zero diagonals is refused when its L has more than this
// many times the entries of AMD's order of the pattern (choose_order).
constexpr long kPairedFill = 8;
// The automatic order of a large pattern without zero diagonals is AMD's, or METIS's where that
// fills L less once AMD's factorization would take more than this many flops (counted as
// factor_flops() counts them): a nested dissection of 100,000 rows takes about a second, the time
// of tens of factorizations below this, and of fewer above.
constexpr double kDissectionFlops = 2e9;

// The automatic kernel is supernodal from this many multiply-adds per factorization on: below it
// the supernodes are narrow and their bookkeeping costs as much as the column-at-a-time kernel saves.
constexpr double kSupernodalFlops = 1e7;

// The memory L may take, in bytes: half of what the process may use (the physical memory, or
// its address-space limit when that is lower).  An order whose L would take more is not
// factorized: the matrix is reported singular, so that Ipopt regularizes it, and the next
// matrix is ordered afresh.
double factor_memory_budget() {
  double bytes = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGESIZE));
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
    bytes = std::min(bytes, static_cast<double>(limit.rlim_cur));
  return bytes / 2.0;
}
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
  // the first entry of every (row, col) pair: an entry listed again only adds to its slot
  std::vector<int> by_row(n + 1, 0), entries(nz), seen(n, -1), first_of(n);
  for (int k = 0; k < nz; ++k) ++by_row[row_[k] + 1];
  for (int j = 0; j < n; ++j) by_row[j + 1] += by_row[j];
  std::copy(by_row.begin(), by_row.end() - 1, fill.begin());
  for (int k = 0; k < nz; ++k) entries[fill[row_[k]]++] = k;
  first_.resize(nz);
  for (int r = 0; r < n; ++r)
    for (int q = by_row[r]; q < by_row[r + 1]; ++q) {
      const int k = entries[q], c = col_[k];
      if (seen[c] != r) {
        seen[c] = r;
        first_of[c] = k;
      }
      first_[k] = first_of[c];
    }
  perm_.clear();
  amd_.clear();
  plain_entries_ = -1;
  zero_diag_.assign(n, 0);
  reorders_ = 0;
  unmatched_ = 0;
  return true;
}

// AMD's order of the pattern (every diagonal taken as present), computed once per pattern.
const std::vector<int>& SparseLDLT::pattern_amd() {
  const int n = n_;
  if (static_cast<int>(amd_.size()) != n) {
    amd_.resize(n);
    double control[AMD_CONTROL], info[AMD_INFO];
    amd_defaults(control);
    if (n > 0 && ::amd_order(n, adj_p_.data(), adj_i_.data(), amd_.data(), control, info) < AMD_OK)
      for (int i = 0; i < n; ++i) amd_[i] = i;
  }
  return amd_;
}

// Entries of L in AMD's order of the pattern: the fill of the matrix with no zero diagonal.
long SparseLDLT::plain_entries() {
  if (plain_entries_ < 0) plain_entries_ = factor_entries_of(pattern_amd());
  return plain_entries_;
}

// AMD order, adjusted for zero-diagonal nodes: such a node is eliminated right after a
// non-zero-diagonal neighbour that no other zero-diagonal node has claimed (its partner).
// Each eliminated prefix then has a perfect matching (partners in pairs, the others on their
// diagonals), so no pivot vanishes structurally; a 1x1 order cannot give every matrix that,
// and a node left without a partner goes last (Ipopt then regularizes and factorizes again).
// AMD itself sees only the pattern, so its order is computed once per pattern and every re-order
// adjusts that same order.
std::vector<int> SparseLDLT::amd_order(const std::vector<char>& zero_diag) {
  const int n = n_;
  const std::vector<int>& amd = pattern_amd();
  std::vector<int> perm;
  std::vector<char> emitted(n, 0), waiting(n, 0), claimed(n, 0);
  std::vector<std::vector<int>> waiters(n);
  auto free_partner = [&](int v) {
    for (int q = adj_p_[v]; q < adj_p_[v + 1]; ++q) {
      int u = adj_i_[q];
      if (emitted[u] && !zero_diag[u] && !claimed[u]) return u;
    }
    return -1;
  };
  auto emit_with_partner = [&](int u) {
    perm.push_back(u);
    emitted[u] = 1;
    if (zero_diag[u]) return;
    for (int w : waiters[u])
      if (waiting[w] && !emitted[w]) {
        claimed[u] = 1;
        waiting[w] = 0;
        perm.push_back(w);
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
      perm.push_back(v);
      emitted[v] = 1;
    } else {
      waiting[v] = 1;
      for (int q = adj_p_[v]; q < adj_p_[v + 1]; ++q) waiters[adj_i_[q]].push_back(v);
    }
  }
  for (int v : amd)
    if (!emitted[v]) {
      perm.push_back(v);
      emitted[v] = 1;
    }
  return perm;
}

// Nested dissection (METIS_NodeND) of the graph in which every zero-diagonal node and a
// non-zero-diagonal neighbour matched to it are one vertex of weight 2; a pair is eliminated
// neighbour first, which gives the zero-diagonal node its pivot (as in amd_order).  The
// matching is fixed before the order, so a pair cannot be split across a separator.  With a
// previous order the vertices keep its sequence instead: a re-order then costs no dissection,
// which takes as long as several factorizations.  Empty when METIS fails; unmatched counts the
// nodes without a partner.
std::vector<int> SparseLDLT::metis_order(const std::vector<char>& zero_diag, const std::vector<int>& previous,
                                         int& unmatched) const {
  const int n = n_;
  // Maximum matching of zero-diagonal nodes to distinct non-zero-diagonal neighbours: greedy
  // (the free neighbour of least degree), then passes of augmenting-path searches (Pothen-Fan)
  // until a pass finds none.
  std::vector<int> mate(n, -1);
  auto degree = [&](int v) { return adj_p_[v + 1] - adj_p_[v]; };
  for (int v = 0; v < n; ++v) {
    if (!zero_diag[v]) continue;
    int best = -1;
    for (int q = adj_p_[v]; q < adj_p_[v + 1]; ++q) {
      int u = adj_i_[q];
      if (!zero_diag[u] && mate[u] < 0 && (best < 0 || degree(u) < degree(best))) best = u;
    }
    if (best >= 0) {
      mate[v] = best;
      mate[best] = v;
    }
  }
  std::vector<int> visited(n, -1), stack, cursor(n);
  for (int pass = 0, found = 1; found; ++pass) {
    found = 0;
    for (int root = 0; root < n; ++root) {
      if (!zero_diag[root] || mate[root] >= 0) continue;
      // depth-first over zero-diagonal nodes; a step goes v -> u (not yet visited) -> mate[u]
      stack.assign(1, root);
      cursor[root] = adj_p_[root];
      while (!stack.empty()) {
        int v = stack.back(), next = -1;
        while (cursor[v] < adj_p_[v + 1] && next < 0) {
          int u = adj_i_[cursor[v]++];
          if (zero_diag[u] || visited[u] == pass) continue;
          visited[u] = pass;
          if (mate[u] < 0) {
            // augment along the stack: every v on it takes the u it went through
            for (size_t t = stack.size(); t-- > 0;) {
              int w = stack[t], prev = mate[w];
              mate[w] = u;
              mate[u] = w;
              u = prev;
            }
            stack.clear();
            found = 1;
            break;
          }
          next = mate[u];
        }
        if (stack.empty()) break;
        if (next >= 0) {
          cursor[next] = adj_p_[next];
          stack.push_back(next);
        } else {
          stack.pop_back();
        }
      }
    }
  }
  // compressed graph: super-node of each node, members listed partner first
  std::vector<int> super(n, -1), sp(1, 0), members;
  for (int v = 0; v < n; ++v) {
    if (super[v] >= 0 || (zero_diag[v] && mate[v] < 0)) continue;
    int u = mate[v];
    super[v] = static_cast<int>(sp.size()) - 1;
    if (u >= 0) {
      super[u] = super[v];
      members.push_back(zero_diag[v] ? u : v);
      members.push_back(zero_diag[v] ? v : u);
    } else {
      members.push_back(v);
    }
    sp.push_back(static_cast<int>(members.size()));
  }
  const int ns = static_cast<int>(sp.size()) - 1;
  unmatched = static_cast<int>(std::count(super.begin(), super.end(), -1));
  // a node without a partner goes right after the last of its neighbours (last if it has none),
  // where its pivot is its Schur complement: all of them at the very end would make a dense block
  auto expand = [&](const std::vector<idx_t>& order) {
    std::vector<int> placed, pos(n, -1);
    placed.reserve(n);
    for (int s : order)
      for (int t = sp[s]; t < sp[s + 1]; ++t) {
        pos[members[t]] = static_cast<int>(placed.size());
        placed.push_back(members[t]);
      }
    std::vector<std::pair<int, int>> late;   // (position of the last neighbour, node)
    for (int v = 0; v < n; ++v)
      if (super[v] < 0) {
        int last = adj_p_[v] == adj_p_[v + 1] ? static_cast<int>(placed.size()) - 1 : -1;
        for (int q = adj_p_[v]; q < adj_p_[v + 1]; ++q) last = std::max(last, pos[adj_i_[q]]);
        late.push_back({last, v});
      }
    std::sort(late.begin(), late.end());
    std::vector<int> perm;
    perm.reserve(n);
    size_t next = 0;
    for (; next < late.size() && late[next].first < 0; ++next) perm.push_back(late[next].second);
    for (int k = 0; k < static_cast<int>(placed.size()); ++k) {
      perm.push_back(placed[k]);
      for (; next < late.size() && late[next].first == k; ++next) perm.push_back(late[next].second);
    }
    return perm;
  };
  std::vector<idx_t> mperm(ns);
  if (!previous.empty()) {
    std::vector<int> first(ns, n);
    for (int k = 0; k < n; ++k)
      if (super[previous[k]] >= 0) first[super[previous[k]]] = std::min(first[super[previous[k]]], k);
    for (int s = 0; s < ns; ++s) mperm[s] = s;
    std::sort(mperm.begin(), mperm.end(), [&](idx_t a, idx_t b) { return first[a] < first[b]; });
    return expand(mperm);
  }
  std::vector<idx_t> xadj(1, 0), adjncy, vwgt(ns), miperm(ns);
  std::vector<int> mark(ns, -1);
  for (int s = 0; s < ns; ++s) {
    mark[s] = s;
    vwgt[s] = sp[s + 1] - sp[s];
    for (int t = sp[s]; t < sp[s + 1]; ++t)
      for (int q = adj_p_[members[t]]; q < adj_p_[members[t] + 1]; ++q) {
        int w = super[adj_i_[q]];
        if (w >= 0 && mark[w] != s) {
          mark[w] = s;
          adjncy.push_back(w);
        }
      }
    xadj.push_back(static_cast<idx_t>(adjncy.size()));
  }
  if (adjncy.empty()) {
    for (int s = 0; s < ns; ++s) mperm[s] = s;   // METIS 5.1 does not take a graph without edges
  } else {
    idx_t nv = ns, options[METIS_NOPTIONS];
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_NUMBERING] = 0;
    if (METIS_NodeND(&nv, xadj.data(), adjncy.data(), vwgt.data(), options, mperm.data(), miperm.data()) != METIS_OK)
      return {};
  }
  return expand(mperm);
}

// The first order of a pattern comes from the ordering asked for (from both, for automatic,
// keeping the one with fewer entries in L; from AMD alone, for automatic, on a large matrix,
// unless it has no zero diagonal and AMD's factorization would take more than kDissectionFlops
// flops, see ldlt.hpp); a re-order stays with the kind of the first.  A METIS re-order that would
// leave more zero-diagonal nodes without a partner is refused (the order is kept): the matrix
// is then singular whatever the order, and each such node, placed last, fills L.  A first order
// of a large matrix that fills L more than kPairedFill times over (below) is refused, and so is
// an order whose L would not fit (factor_memory_budget): a re-order refused by its count of L
// keeps the previous order; a first order, or one refused by the supernodal panels (counted
// after the symbolic phase), leaves the pattern without one (perm_ empty), to be ordered afresh
// at the next factorization.
bool SparseLDLT::choose_order(const std::vector<char>& zero_diag) {
  const Stopwatch watch(order_seconds_);
  std::vector<int> previous;
  previous.swap(perm_);
  const bool reorder = !previous.empty();
  if (!reorder) {
    chosen_ = ordering_ == Ordering::metis || (ordering_ == Ordering::automatic && n_ < kLargeRows) ? Ordering::metis
                                                                                                   : Ordering::amd;
  }
  if (chosen_ == Ordering::metis) {
    int unmatched = 0;
    perm_ = metis_order(zero_diag, previous, unmatched);
    if (reorder && unmatched > unmatched_) {
      perm_.swap(previous);
      return false;
    }
    unmatched_ = unmatched;
  }
  long entries = 0;
  if (perm_.empty()) {
    perm_ = amd_order(zero_diag);
    chosen_ = Ordering::amd;
    double flops = 0.0;
    entries = factor_entries_of(perm_, &flops);
    const bool lasting = std::find(zero_diag.begin(), zero_diag.end(), 1) == zero_diag.end();
    if (!reorder && ordering_ == Ordering::automatic && lasting && flops > kDissectionFlops) {
      int unmatched = 0;
      std::vector<int> metis = metis_order(zero_diag, {}, unmatched);
      const long metis_entries = metis.empty() ? LONG_MAX : factor_entries_of(metis);
      if (metis_entries < entries) {
        perm_.swap(metis);
        chosen_ = Ordering::metis;
        unmatched_ = unmatched;
        entries = metis_entries;
      }
    }
  } else {
    entries = factor_entries_of(perm_);
    if (!reorder && ordering_ == Ordering::automatic) {
      std::vector<int> amd = amd_order(zero_diag);
      const long amd_entries = factor_entries_of(amd);
      if (amd_entries < entries) {
        perm_.swap(amd);
        chosen_ = Ordering::amd;
        entries = amd_entries;
      }
    }
  }
  // Zero-diagonal nodes the pairing left without a partner are eliminated last, where they form a
  // dense block: a warm start's first matrix (the new rows' multipliers zero, five times the zero
  // diagonals of the matrices after it) gets an L 50-100 times that of the same pattern with its
  // diagonal present, whose symbolic phase alone takes as long as tens of factorizations. Such a first order is not factorized: the
  // matrix is reported singular, Ipopt regularizes it (which leaves no zero diagonal), and the
  // next matrix is ordered afresh.
  if (!reorder && n_ >= kLargeRows && std::find(zero_diag.begin(), zero_diag.end(), 1) != zero_diag.end() &&
      entries > kPairedFill * plain_entries()) {
    perm_.clear();
    return false;
  }
  // L's column pointers are ints, and its values at least a double per entry
  if (entries > INT_MAX || static_cast<double>(entries) * sizeof(double) > factor_memory_budget()) {
    perm_.swap(previous);
    return false;
  }
  if (chosen_ == Ordering::amd) unmatched_ = 0;   // not counted for AMD orders
  zero_diag_ = zero_diag;
  if (!symbolic()) {
    perm_.clear();
    return false;
  }
  return true;
}

// Entries of L below the diagonal for the order perm, counted without forming L: CXSparse's column
// counts (Gilbert, Ng and Peyton; time about linear in the entries of A) of the upper triangle of
// P A P^T.  LDL's symbolic phase takes time linear in the entries of L, which a warm start's
// first matrix, ordered with a zero on every constraint row, can make minutes.  LONG_MAX when
// CXSparse runs out of memory.  With flops, also the flops of a factorization in that order.
long SparseLDLT::factor_entries_of(const std::vector<int>& perm, double* flops) const {
  const int n = n_;
  std::vector<int> pinv(n);
  for (int k = 0; k < n; ++k) pinv[perm[k]] = k;
  cs_di a{adj_p_[n], n, n, const_cast<int*>(adj_p_.data()), const_cast<int*>(adj_i_.data()), nullptr, -1};
  const std::unique_ptr<cs_di, decltype(&cs_di_spfree)> upper(cs_di_symperm(&a, pinv.data(), 0), cs_di_spfree);
  if (!upper) return LONG_MAX;
  const std::unique_ptr<int, decltype(&cs_di_free)> parent(cs_di_etree(upper.get(), 0), cs_di_free);
  if (!parent) return LONG_MAX;
  const std::unique_ptr<int, decltype(&cs_di_free)> post(cs_di_post(parent.get(), n), cs_di_free);
  if (!post) return LONG_MAX;
  const std::unique_ptr<int, decltype(&cs_di_free)> counts(cs_di_counts(upper.get(), parent.get(), post.get(), 0),
                                                          cs_di_free);
  if (!counts) return LONG_MAX;
  long entries = -static_cast<long>(n);   // the counts include the diagonal
  double squares = 0.0;   // the sum of c^2 over the columns: factor_flops() without its 2c
  for (int j = 0; j < n; ++j) {
    const double below = counts.get()[j] - 1;
    entries += counts.get()[j];
    squares += below * below;
  }
  if (flops) *flops = squares;
  return entries;
}

// The same elimination with every subtree's columns contiguous: a postorder of the elimination
// tree (parent) of P A P^T (children in their order), which keeps the entries of L and every
// pivot (a column's pivot depends only on its descendants) and lets columns of one pattern form
// supernodes.
std::vector<int> SparseLDLT::postordered(const std::vector<int>& perm, const std::vector<int>& parent) const {
  const int n = n_;
  std::vector<int> head(n, -1), next(n, -1), stack, order;
  order.reserve(n);
  for (int j = n - 1; j >= 0; --j)
    if (parent[j] >= 0) {
      next[j] = head[parent[j]];
      head[parent[j]] = j;
    }
  for (int root = 0; root < n; ++root) {
    if (parent[root] >= 0) continue;
    stack.assign(1, root);
    while (!stack.empty()) {
      const int j = stack.back();
      if (head[j] >= 0) {
        const int child = head[j];
        head[j] = next[child];
        stack.push_back(child);
      } else {
        stack.pop_back();
        order.push_back(perm[j]);
      }
    }
  }
  return order;
}

// The upper triangle of P A P^T (cp_, ci_) with the slot of every pattern entry, and SuiteSparse
// LDL's symbolic phase on it: the elimination tree, the column counts and pointers of L.
void SparseLDLT::permuted_pattern() {
  const int n = n_;
  const int nz = static_cast<int>(row_.size());
  std::vector<int> iperm(n);
  for (int k = 0; k < n; ++k) iperm[perm_[k]] = k;
  // each pair's entries go to column max(i, j) in the order of their first entries
  std::vector<int> cp(n + 1, 0);
  for (int k = 0; k < nz; ++k)
    if (first_[k] == k) ++cp[std::max(iperm[row_[k]], iperm[col_[k]]) + 1];
  for (int j = 0; j < n; ++j) cp[j + 1] += cp[j];
  std::vector<int> next(cp.begin(), cp.end() - 1), ci(cp[n]);
  slot_.resize(nz);
  for (int k = 0; k < nz; ++k) {
    if (first_[k] != k) {
      slot_[k] = slot_[first_[k]];
      continue;
    }
    const int a = iperm[row_[k]], b = iperm[col_[k]];
    slot_[k] = next[std::max(a, b)]++;
    ci[slot_[k]] = std::min(a, b);
  }
  cp_.swap(cp);
  ci_.swap(ci);
  cx_.assign(ci_.size(), 0.0);
  parent_.assign(n, -1);
  lnz_.assign(n, 0);
  flag_.assign(n, 0);
  pattern_.assign(n, 0);
  lp_.assign(n + 1, 0);
  ldl_symbolic(n, cp_.data(), ci_.data(), lp_.data(), parent_.data(), lnz_.data(), flag_.data(), nullptr, nullptr);
}

// The kernel of the order (for the supernodal one the order is postordered; the simplicial one
// keeps it as it is, rounding and all), then the upper triangle of P A P^T, the elimination tree,
// the column counts of L and the supernodes. The counts of the order as chosen decide the kernel,
// so the simplicial kernel's order is laid out once.  False when the supernodal panels would not
// fit in factor_memory_budget() (nothing is allocated for them then).
bool SparseLDLT::symbolic() {
  ++orders_;
  const int n = n_;
  kernel_ = kernel_asked_;
  permuted_pattern();
  if (kernel_ == Kernel::automatic) {
    double flops = 0.0;
    for (int c : lnz_) flops += static_cast<double>(c) * c;
    kernel_ = flops >= kSupernodalFlops ? Kernel::supernodal : Kernel::simplicial;
  }
  if (kernel_ == Kernel::supernodal) {
    perm_ = postordered(perm_, parent_);
    permuted_pattern();
  }
  factor_flops_ = 0.0;
  for (int c : lnz_) factor_flops_ += static_cast<double>(c) * c + 2.0 * c;
  if (kernel_ == Kernel::supernodal) {
    supernodal_.set_threads(threads_);
    if (!supernodal_.analyse(n, cp_, ci_, parent_, lnz_, factor_memory_budget())) return false;
    li_.clear();
    lx_.clear();
  } else {
    supernodal_ = SupernodalLDLT();
    li_.assign(lp_[n], 0);
    lx_.assign(lp_[n], 0.0);
    d_.assign(n, 0.0);
    work_.assign(n, 0.0);
  }
  solve_work_.assign(n, 0.0);
  return true;
}

// Symmetric Ruiz equilibration of P A P^T in place: scale_ holds S with every row of S A S
// of largest magnitude close to 1.  The inertia is unchanged (S A S is congruent to A).
void SparseLDLT::equilibrate() {
  const int n = n_;
  scale_.assign(n, 1.0);
  std::vector<double> rmax(n);
  for (int pass = 0; pass < kRuizPasses; ++pass) {
    std::fill(rmax.begin(), rmax.end(), 0.0);
    // column j holds rows i <= j: its own maximum stays in a register, not a chain of stores to rmax[j]
    for (int j = 0; j < n; ++j) {
      double column = 0.0;
      for (int p = cp_[j]; p < cp_[j + 1]; ++p) {
        const double v = std::fabs(cx_[p]);
        const int i = ci_[p];
        rmax[i] = std::max(rmax[i], v);
        column = std::max(column, v);
      }
      rmax[j] = std::max(rmax[j], column);
    }
    for (int i = 0; i < n; ++i) rmax[i] = rmax[i] > 0.0 ? 1.0 / std::sqrt(rmax[i]) : 1.0;
    for (int j = 0; j < n; ++j) {
      const double column = rmax[j];
      for (int p = cp_[j]; p < cp_[j + 1]; ++p) cx_[p] *= rmax[ci_[p]] * column;
    }
    for (int i = 0; i < n; ++i) scale_[i] *= rmax[i];
  }
}

// The numeric phase on S P A P^T S, by the kernel of the order: SuiteSparse LDL's up-looking one
// (which stops at an exact zero pivot; a non-finite one spreads to the pivots after it) or the
// supernodal one.  The first zero or non-finite pivot makes the matrix singular.
SparseLDLT::Status SparseLDLT::numeric(const double* val, int& bad_node) {
  const int n = n_;
  const int nz = static_cast<int>(row_.size());
  std::fill(cx_.begin(), cx_.end(), 0.0);
  for (int k = 0; k < nz; ++k) cx_[slot_[k]] += val[k];
  equilibrate();
  int k = n;
  const double* d = d_.data();
  if (kernel_ == Kernel::supernodal) {
    k = supernodal_.factor(cx_);
    d = supernodal_.pivots().data();
  } else {
    k = ldl_numeric(n, cp_.data(), ci_.data(), cx_.data(), lp_.data(), parent_.data(), lnz_.data(), li_.data(),
                    lx_.data(), d_.data(), work_.data(), pattern_.data(), flag_.data(), nullptr, nullptr);
    for (int j = 0; j < k; ++j)
      if (!std::isfinite(d_[j])) k = j;
  }
  negatives_ = 0;
  if (k < n) {
    bad_node = perm_[k];
    rank_ = k;
    return Status::singular;
  }
  for (int j = 0; j < n; ++j) negatives_ += d[j] < 0;
  rank_ = n;
  return Status::ok;
}

// The order is chosen at the first factorization, and, from kLargeRows rows on, again when a later
// matrix has at most half as many zero diagonals as the one the order was chosen for: Ipopt's
// first matrix has a zero on every constraint row, and once Ipopt regularizes them (δ_c > 0) an
// order that need not pair them fills far less; small systems keep their first order, whose pivot
// sequence leads Ipopt to the optima the bundled cases are known by. A METIS order that left nodes
// without a partner is chosen again at every fall in the count: a warm start's first matrix (zero
// bound multipliers) can have more zero diagonals than partners.
SparseLDLT::Status SparseLDLT::factor(const double* val) {
  std::vector<double> diag(n_, 0.0);
  for (size_t k = 0; k < row_.size(); ++k)
    if (row_[k] == col_[k]) diag[row_[k]] += val[k];
  std::vector<char> zero(n_, 0);
  for (int i = 0; i < n_; ++i) zero[i] = diag[i] == 0.0;
  const int count = static_cast<int>(std::count(zero.begin(), zero.end(), 1));
  const bool halved = n_ >= kLargeRows && zero_count_ > 0 && 2 * count <= zero_count_;
  if (perm_.empty() || halved || (unmatched_ > 0 && count < zero_count_)) {
    perm_.clear();
    zero_count_ = count;
    if (!choose_order(zero)) {   // no order for this matrix
      negatives_ = rank_ = 0;
      return Status::singular;
    }
  }
  int bad = -1;
  Status st = numeric(val, bad);
  const int allowed = n_ < kLargeRows ? kMaxReorders : kMaxReordersLarge;
  while (st == Status::singular && !zero_diag_[bad] && reorders_ < allowed) {
    ++reorders_;
    std::vector<char> zero = zero_diag_;
    zero[bad] = 1;
    if (!choose_order(zero)) break;
    st = numeric(val, bad);
  }
  return st;
}

void SparseLDLT::solve(double* b) const {
  const int n = n_;
  std::vector<double>& x = solve_work_;
  for (int k = 0; k < n; ++k) x[k] = b[perm_[k]] * scale_[k];
  if (kernel_ == Kernel::supernodal) {
    supernodal_.solve(x.data());
  } else {
    int* lp = const_cast<int*>(lp_.data());
    int* li = const_cast<int*>(li_.data());
    double* lx = const_cast<double*>(lx_.data());
    ldl_lsolve(n, x.data(), lp, li, lx);
    ldl_dsolve(n, x.data(), const_cast<double*>(d_.data()));
    ldl_ltsolve(n, x.data(), lp, li, lx);
  }
  for (int k = 0; k < n; ++k) b[perm_[k]] = x[k] * scale_[k];
}

}  // namespace nlsolve
