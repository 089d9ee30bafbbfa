// expr.cpp - tape compilation and derivative sweeps (see expr.hpp for the method).
#include "expr.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace nlsolve {

namespace {
inline bool is_unary(uint8_t op) { return op >= Evaluator::T_SQR; }
inline bool is_binary(uint8_t op) { return op >= Evaluator::T_MUL && op <= Evaluator::T_ATAN2; }
}  // namespace

Evaluator::Evaluator(const Problem& p, int objno, HessianPattern pattern)
    : n_(p.n), m_(p.m), objno_(objno), pattern_(pattern) {
  if (objno_ >= p.nobj) objno_ = -1;
  build(p);
  x_.assign(n_, 0.0);
  adj_.assign(maxlen_ + 1, 0.0);
  size_t vec = 0;
  for (const Term& t : terms_)
    if (static_cast<size_t>(t.len) * t.nv <= kVecLimit) vec = std::max(vec, static_cast<size_t>(t.len) * t.nv);
  vtan_.assign(vec + 1, 0.0);
  vsadj_.assign(vec + 1, 0.0);
  tan_.assign(maxlen_ + 1, 0.0);
  sadj_.assign(maxlen_ + 1, 0.0);
}

// ------------------------------------------------------------------ compilation

int Evaluator::emit(const TNode& t) {
  nodes_.push_back(t);
  return static_cast<int>(nodes_.size()) - 1 - term_start_;
}

// Emits one operation on already emitted slots s[0..ns-1], folding constants.
int Evaluator::emit_op(int op, const int* s, int ns) {
  auto isc = [&](int k) { return nodes_[term_start_ + s[k]].op == T_CONST; };
  auto cv = [&](int k) { return nodes_[term_start_ + s[k]].c; };
  auto aff = [&](double c0, const int* ks, const double* ws, int cnt) {
    TNode t{T_AFF, static_cast<int32_t>(aff_kid_.size()), 0, c0, 0.0};
    int used = 0;
    for (int k = 0; k < cnt; ++k) {
      const TNode& ch = nodes_[term_start_ + ks[k]];
      if (ch.op == T_CONST) {
        t.c += ws[k] * ch.c;
      } else {
        aff_kid_.push_back(ks[k]);
        aff_w_.push_back(ws[k]);
        ++used;
      }
    }
    t.b = used;
    if (used == 0) return emit(TNode{T_CONST, 0, 0, t.c, 0.0});
    if (used == 1 && t.c == 0.0 && aff_w_.back() == 1.0) {
      int only = aff_kid_.back();
      aff_kid_.pop_back();
      aff_w_.pop_back();
      return only;
    }
    return emit(t);
  };
  auto unary = [&](uint8_t u, double c = 0.0, double c2 = 0.0) {
    return emit(TNode{u, s[0], 0, c, c2});
  };
  auto binary = [&](uint8_t b) { return emit(TNode{b, s[0], s[1], 0.0, 0.0}); };

  // Constant folding of a whole operation: evaluate it with the forward code on a scratch node.
  bool allc = true;
  for (int k = 0; k < ns; ++k) allc = allc && isc(k);

  double one = 1.0, mone = -1.0;
  switch (op) {
    case 0: { double w[2] = {1, 1}; return aff(0.0, s, w, 2); }
    case 1: { double w[2] = {1, -1}; return aff(0.0, s, w, 2); }
    case 16: return aff(0.0, s, &mone, 1);
    case 54: {
      std::vector<double> w(ns, 1.0);
      return aff(0.0, s, w.data(), ns);
    }
    case 2:
      if (isc(0) && isc(1)) return emit(TNode{T_CONST, 0, 0, cv(0) * cv(1), 0.0});
      if (isc(0)) { double w = cv(0); return aff(0.0, s + 1, &w, 1); }
      if (isc(1)) { double w = cv(1); return aff(0.0, s, &w, 1); }
      return binary(T_MUL);
    case 3:
      if (isc(0) && isc(1)) return emit(TNode{T_CONST, 0, 0, cv(0) / cv(1), 0.0});
      if (isc(1) && cv(1) != 0.0) { double w = 1.0 / cv(1); return aff(0.0, s, &w, 1); }
      return binary(T_DIV);
    case 5: case 76: case 78:
      if (isc(0) && isc(1)) return emit(TNode{T_CONST, 0, 0, std::pow(cv(0), cv(1)), 0.0});
      if (isc(1)) {
        double e = cv(1);
        if (e == 1.0) return aff(0.0, s, &one, 1);
        if (e == 0.0) return emit(TNode{T_CONST, 0, 0, 1.0, 0.0});
        if (e == 2.0) return unary(T_SQR);
        return unary(T_POWC, e);
      }
      if (isc(0)) {
        double base = cv(0);
        return emit(TNode{T_CPOW, s[1], 0, base, std::log(base)});
      }
      return binary(T_POW);
    case 77:
      if (allc) return emit(TNode{T_CONST, 0, 0, cv(0) * cv(0), 0.0});
      return unary(T_SQR);
    case 48:
      if (allc) return emit(TNode{T_CONST, 0, 0, std::atan2(cv(0), cv(1)), 0.0});
      return binary(T_ATAN2);
    default: break;
  }
  uint8_t u;
  double (*f)(double) = nullptr;
  switch (op) {
    case 15: u = T_ABS; f = std::fabs; break;
    case 37: u = T_TANH; f = std::tanh; break;
    case 38: u = T_TAN; f = std::tan; break;
    case 39: u = T_SQRT; f = std::sqrt; break;
    case 40: u = T_SINH; f = std::sinh; break;
    case 41: u = T_SIN; f = std::sin; break;
    case 42: u = T_LOG10; f = std::log10; break;
    case 43: u = T_LOG; f = std::log; break;
    case 44: u = T_EXP; f = std::exp; break;
    case 45: u = T_COSH; f = std::cosh; break;
    case 46: u = T_COS; f = std::cos; break;
    case 47: u = T_ATANH; f = std::atanh; break;
    case 49: u = T_ATAN; f = std::atan; break;
    case 50: u = T_ASINH; f = std::asinh; break;
    case 51: u = T_ASIN; f = std::asin; break;
    case 52: u = T_ACOSH; f = std::acosh; break;
    case 53: u = T_ACOS; f = std::acos; break;
    default: throw std::logic_error("unsupported opcode reached the compiler");
  }
  if (allc) return emit(TNode{T_CONST, 0, 0, f(cv(0)), 0.0});
  return unary(u);
}

// Compiles the tree rooted at `root` into a new term of function fn with coefficient w.
void Evaluator::compile_term(const Problem& p, int fn, int root, double w) {
  const ExprPool& E = p.pool;
  term_start_ = static_cast<int>(nodes_.size());
  ++memo_tag_;
  term_vars_.clear();
  auto var_slot = [&](int v) {
    if (var_memo_tag_[v] == memo_tag_) return var_memo_[v];
    int s = emit(TNode{T_VAR, v, 0, 0.0, 0.0});
    var_memo_tag_[v] = memo_tag_;
    var_memo_[v] = s;
    term_vars_.push_back({v, s});
    return s;
  };
  struct Frame {
    int node;
    int next;
    int dv;   // >= 0: finishing defined variable dv
  };
  std::vector<Frame> st;
  std::vector<int> rs;
  st.push_back({root, 0, -1});
  std::vector<int> tmp;
  while (!st.empty()) {
    Frame& f = st.back();
    if (f.dv >= 0) {
      int d = f.dv;
      int es = rs.back();
      rs.pop_back();
      const DefVar& dv = p.defvars[d];
      int s = es;
      if (!dv.lin.empty()) {
        std::vector<int> ks;
        std::vector<double> ws;
        for (const LinTerm& lt : dv.lin) {
          ks.push_back(var_slot(lt.var));
          ws.push_back(lt.coef);
        }
        ks.push_back(es);
        ws.push_back(1.0);
        int cnt = static_cast<int>(ks.size());
        // reuse emit_op's affine folding through a sumlist of scaled slots
        TNode t{T_AFF, static_cast<int32_t>(aff_kid_.size()), 0, 0.0, 0.0};
        int used = 0;
        for (int k = 0; k < cnt; ++k) {
          const TNode& ch = nodes_[term_start_ + ks[k]];
          if (ch.op == T_CONST) t.c += ws[k] * ch.c;
          else { aff_kid_.push_back(ks[k]); aff_w_.push_back(ws[k]); ++used; }
        }
        t.b = used;
        s = used ? emit(t) : emit(TNode{T_CONST, 0, 0, t.c, 0.0});
      }
      dv_memo_tag_[d] = memo_tag_;
      dv_memo_[d] = s;
      st.pop_back();
      rs.push_back(s);
      continue;
    }
    const ENode& e = E.nodes[f.node];
    if (e.op == OP_NUM) {
      st.pop_back();
      rs.push_back(emit(TNode{T_CONST, 0, 0, e.c, 0.0}));
      continue;
    }
    if (e.op == OP_VAR) {
      if (e.idx < p.n) {
        st.pop_back();
        rs.push_back(var_slot(e.idx));
        continue;
      }
      int d = e.idx - p.n;
      if (dv_memo_tag_[d] == memo_tag_) {
        st.pop_back();
        rs.push_back(dv_memo_[d]);
        continue;
      }
      f.dv = d;   // finish after its expression
      st.push_back({p.defvars[d].expr, 0, -1});
      continue;
    }
    if (f.next < e.nk) {
      int child = E.kid(f.node)[f.next++];
      st.push_back({child, 0, -1});
      continue;
    }
    int nk = e.nk;
    tmp.assign(rs.end() - nk, rs.end());
    rs.resize(rs.size() - nk);
    int op = e.op;
    st.pop_back();
    rs.push_back(emit_op(op, tmp.data(), nk));
  }
  int root_slot = rs.back();
  int len = static_cast<int>(nodes_.size()) - term_start_;
  // The root must be the last node: append an identity if folding returned an earlier slot.
  if (root_slot != len - 1) {
    TNode t{T_AFF, static_cast<int32_t>(aff_kid_.size()), 1, 0.0, 0.0};
    aff_kid_.push_back(root_slot);
    aff_w_.push_back(1.0);
    emit(t);
    ++len;
  }
  // Dead-node elimination: constants folded into affine nodes and operands of folded
  // operations stay behind on the tape; keep only what the root needs.
  {
    std::vector<char> live(len, 0);
    live[len - 1] = 1;
    for (int i = len - 1; i >= 0; --i) {
      if (!live[i]) continue;
      const TNode& q = nodes_[term_start_ + i];
      if (q.op == T_AFF) {
        for (int k = 0; k < q.b; ++k) live[aff_kid_[q.a + k]] = 1;
      } else if (q.op != T_VAR && q.op != T_CONST) {
        live[q.a] = 1;
        if (is_binary(q.op)) live[q.b] = 1;
      }
    }
    std::vector<int> newidx(len, -1);
    int w2 = 0;
    for (int i = 0; i < len; ++i) {
      if (!live[i]) continue;
      TNode q = nodes_[term_start_ + i];
      if (q.op == T_AFF) {
        for (int k = 0; k < q.b; ++k) aff_kid_[q.a + k] = newidx[aff_kid_[q.a + k]];
      } else if (q.op != T_VAR && q.op != T_CONST) {
        q.a = newidx[q.a];
        if (is_binary(q.op)) q.b = newidx[q.b];
      }
      newidx[i] = w2;
      nodes_[term_start_ + w2] = q;
      ++w2;
    }
    nodes_.resize(term_start_ + w2);
    len = w2;
    std::vector<std::pair<int, int>> kept;
    for (auto& pr : term_vars_)
      if (live[pr.second]) kept.push_back({pr.first, newidx[pr.second]});
    term_vars_.swap(kept);
  }
  const TNode& r = nodes_.back();
  if (r.op == T_CONST) {   // the whole term is a constant
    Func& F = fn < 0 ? obj_ : cons_[fn];
    F.c0 += w * r.c;
    nodes_.resize(term_start_);
    return;
  }
  Term t;
  t.fn = fn;
  t.w = w;
  t.start = term_start_;
  t.len = len;
  std::sort(term_vars_.begin(), term_vars_.end());
  t.vstart = static_cast<int>(tvar_slot_.size());
  t.nv = static_cast<int>(term_vars_.size());
  for (size_t q = 0; q < term_vars_.size(); ++q) {
    tvar_glob_.push_back(term_vars_[q].first);
    tvar_slot_.push_back(term_vars_[q].second);
    nodes_[term_start_ + term_vars_[q].second].b = static_cast<int32_t>(q);   // direction of a T_VAR
  }
  t.hstart = 0;
  t.product = -1;
  t.nonlinear = false;
  for (int i = term_start_; i < term_start_ + len; ++i) {
    uint8_t op = nodes_[i].op;
    if (op != T_VAR && op != T_CONST && op != T_AFF) {
      t.nonlinear = true;
      break;
    }
  }
  maxlen_ = std::max(maxlen_, static_cast<size_t>(len));
  terms_.push_back(t);
}

// Which pairs (j, l >= j) of the term's local variables its Hessian can join, in hpos_ order.
// Forward over the tape: dep[i] is the set of variables node i depends on; a node whose operation
// has a nonzero second partial in its operands joins every variable of one operand with every
// variable of the other (d2ab) or of itself (d2aa, d2bb). Products have no d2aa or d2bb, quotients
// no d2aa, abs and x^1 none at all; an affine node leaves out the operands it weighs by 0.
std::vector<char> Evaluator::hessian_pattern(const Term& T) const {
  const int K = T.nv;
  if (pattern_ == HessianPattern::term_blocks) return std::vector<char>(static_cast<size_t>(K) * (K + 1) / 2, 1);
  const size_t words = (static_cast<size_t>(K) + 63) / 64;
  std::vector<uint64_t> dep(static_cast<size_t>(T.len) * words, 0);
  std::vector<char> joined(static_cast<size_t>(K) * K, 0);
  auto set_of = [&](int i) { return dep.data() + static_cast<size_t>(i) * words; };
  auto join = [&](const uint64_t* a, const uint64_t* b) {
    for (size_t wa = 0; wa < words; ++wa)
      for (uint64_t ba = a[wa]; ba; ba &= ba - 1) {
        const int j = static_cast<int>(wa * 64 + __builtin_ctzll(ba));
        for (size_t wb = 0; wb < words; ++wb)
          for (uint64_t bb = b[wb]; bb; bb &= bb - 1) {
            const int l = static_cast<int>(wb * 64 + __builtin_ctzll(bb));
            joined[static_cast<size_t>(std::min(j, l)) * K + std::max(j, l)] = 1;
          }
      }
  };
  const TNode* nd = nodes_.data() + T.start;
  for (int i = 0; i < T.len; ++i) {
    const TNode& q = nd[i];
    uint64_t* d = set_of(i);
    switch (q.op) {
      case T_VAR: d[q.b / 64] |= uint64_t{1} << (q.b % 64); break;
      case T_CONST: break;
      case T_AFF: {
        const int32_t* k = aff_kid_.data() + q.a;
        const double* weight = aff_w_.data() + q.a;
        for (int jj = 0; jj < q.b; ++jj)   // 0 * x adds nothing (files written with 0 coefficients)
          if (weight[jj] != 0.0)
            for (size_t w = 0; w < words; ++w) d[w] |= set_of(k[jj])[w];
        break;
      }
      default: {
        const uint64_t* a = set_of(q.a);
        const uint64_t* b = is_binary(q.op) ? set_of(q.b) : nullptr;
        for (size_t w = 0; w < words; ++w) d[w] = a[w] | (b ? b[w] : 0);
        switch (q.op) {
          case T_MUL: join(a, b); break;
          case T_DIV: join(a, b); join(b, b); break;
          case T_POW: case T_ATAN2: join(d, d); break;
          case T_ABS: break;
          case T_POWC: if (q.c != 1.0 && q.c != 0.0) join(a, a); break;
          default: join(a, a); break;   // every other unary function is curved
        }
      }
    }
  }
  std::vector<char> pattern;
  pattern.reserve(static_cast<size_t>(K) * (K + 1) / 2);
  for (int j = 0; j < K; ++j)
    for (int l = j; l < K; ++l) pattern.push_back(joined[static_cast<size_t>(j) * K + l]);
  return pattern;
}

void Evaluator::build(const Problem& p) {
  const ExprPool& E = p.pool;
  var_memo_.assign(p.n, 0);
  var_memo_tag_.assign(p.n, 0);
  dv_memo_.assign(p.nv(), 0);
  dv_memo_tag_.assign(p.nv(), 0);
  cons_.assign(m_, Func());
  obj_lin_.assign(n_, 0.0);

  std::vector<double> lin(n_, 0.0);
  std::vector<int> lin_stamp(n_, -2), touched;  // stamp = function id (-1 objective)
  // Splits function fn (root node) into constant, linear and nonlinear terms.
  std::vector<int> dv_split_tag(p.nv(), 0);
  int split_tag = 0;
  auto split = [&](int fn, int root) {
    Func& F = fn < 0 ? obj_ : cons_[fn];
    F.t0 = static_cast<int>(terms_.size());
    ++split_tag;
    std::vector<std::pair<int, double>> st;
    st.push_back({root, 1.0});
    while (!st.empty()) {
      auto [node, w] = st.back();
      st.pop_back();
      if (w == 0.0) continue;
      const ENode& e = E.nodes[node];
      const int* k = E.kid(node);
      switch (e.op) {
        case OP_NUM:
          (fn < 0 ? obj_ : cons_[fn]).c0 += w * e.c;
          continue;
        case OP_VAR:
          if (e.idx < p.n) {
            if (lin_stamp[e.idx] != fn) {
              lin_stamp[e.idx] = fn;
              lin[e.idx] = 0.0;
              touched.push_back(e.idx);
            }
            lin[e.idx] += w;
          } else {
            // A defined variable's affine top is merged into the function once; a second
            // occurrence becomes a term of its own (expanding every occurrence could take
            // exponential time on chains such as V1 = V0 + V0, V2 = V1 + V1, ...).
            int dvi = e.idx - p.n;
            if (dv_split_tag[dvi] == split_tag) break;
            dv_split_tag[dvi] = split_tag;
            const DefVar& d = p.defvars[dvi];
            for (const LinTerm& lt : d.lin) {
              if (lin_stamp[lt.var] != fn) {
                lin_stamp[lt.var] = fn;
                lin[lt.var] = 0.0;
                touched.push_back(lt.var);
              }
              lin[lt.var] += w * lt.coef;
            }
            st.push_back({d.expr, w});
          }
          continue;
        case 0:
          st.push_back({k[1], w});
          st.push_back({k[0], w});
          continue;
        case 1:
          st.push_back({k[1], -w});
          st.push_back({k[0], w});
          continue;
        case 16:
          st.push_back({k[0], -w});
          continue;
        case 54:
          for (int i = e.nk - 1; i >= 0; --i) st.push_back({k[i], w});
          continue;
        case 2:
          if (E.nodes[k[0]].op == OP_NUM) { st.push_back({k[1], w * E.nodes[k[0]].c}); continue; }
          if (E.nodes[k[1]].op == OP_NUM) { st.push_back({k[0], w * E.nodes[k[1]].c}); continue; }
          break;
        case 3:
          if (E.nodes[k[1]].op == OP_NUM && E.nodes[k[1]].c != 0.0) {
            st.push_back({k[0], w / E.nodes[k[1]].c});
            continue;
          }
          break;
        default:
          break;
      }
      compile_term(p, fn, node, w);
    }
    (fn < 0 ? obj_ : cons_[fn]).t1 = static_cast<int>(terms_.size());
  };

  // Objective.
  if (objno_ >= 0) {
    touched.clear();
    split(-1, p.obj_expr[objno_]);
    for (int v : touched) obj_lin_[v] += lin[v];
    for (const LinTerm& lt : p.obj_lin[objno_]) obj_lin_[lt.var] += lt.coef;
  }
  // Constraints and the Jacobian structure (row-wise: J entries, then anything missing).
  jrow_start_.assign(m_ + 1, 0);
  std::vector<int> pos_of(n_, -1);
  for (int i = 0; i < m_; ++i) {
    touched.clear();
    split(i, p.con_expr[i]);
    jrow_start_[i] = static_cast<int>(jcol_.size());
    for (const LinTerm& lt : p.con_lin[i]) {
      pos_of[lt.var] = static_cast<int>(jcol_.size());
      jrow_.push_back(i);
      jcol_.push_back(lt.var);
      jlin_.push_back(lt.coef);
    }
    auto position = [&](int v) {
      int q = pos_of[v];
      if (q >= jrow_start_[i] && q < static_cast<int>(jcol_.size()) && jcol_[q] == v) return q;
      pos_of[v] = static_cast<int>(jcol_.size());
      jrow_.push_back(i);
      jcol_.push_back(v);
      jlin_.push_back(0.0);
      return pos_of[v];
    };
    for (int v : touched) jlin_[position(v)] += lin[v];
    for (int t = cons_[i].t0; t < cons_[i].t1; ++t) {
      const Term& T = terms_[t];
      for (int q = 0; q < T.nv; ++q) {
        int v = tvar_glob_[T.vstart + q];
        position(v);
      }
    }
  }
  jrow_start_[m_] = static_cast<int>(jcol_.size());
  // Jacobian positions of every constraint term's variables.
  tjpos_.assign(tvar_glob_.size(), -1);
  for (int i = 0; i < m_; ++i) {
    int r0 = jrow_start_[i], r1 = jrow_start_[i + 1];
    for (int q = r0; q < r1; ++q) pos_of[jcol_[q]] = q;
    for (int t = cons_[i].t0; t < cons_[i].t1; ++t) {
      const Term& T = terms_[t];
      for (int q = 0; q < T.nv; ++q) tjpos_[T.vstart + q] = pos_of[tvar_glob_[T.vstart + q]];
    }
  }
  // Hessian structure: union of the terms' structural patterns (lower triangle).
  std::vector<std::vector<char>> patterns(terms_.size());
  std::vector<uint64_t> keys;
  for (size_t k = 0; k < terms_.size(); ++k) {
    const Term& T = terms_[k];
    if (!T.nonlinear) continue;
    patterns[k] = hessian_pattern(T);
    const int* g = tvar_glob_.data() + T.vstart;
    size_t q = 0;
    for (int j = 0; j < T.nv; ++j)
      for (int l = j; l < T.nv; ++l, ++q)
        if (patterns[k][q]) keys.push_back((static_cast<uint64_t>(g[l]) << 32) | static_cast<uint32_t>(g[j]));
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  hrow_.resize(keys.size());
  hcol_.resize(keys.size());
  for (size_t q = 0; q < keys.size(); ++q) {
    hrow_[q] = static_cast<int>(keys[q] >> 32);
    hcol_[q] = static_cast<int>(keys[q] & 0xffffffffu);
  }
  for (size_t k = 0; k < terms_.size(); ++k) {
    Term& T = terms_[k];
    if (!T.nonlinear) continue;
    T.hstart = static_cast<int>(hpos_.size());
    const int* g = tvar_glob_.data() + T.vstart;
    size_t q = 0;
    for (int j = 0; j < T.nv; ++j)
      for (int l = j; l < T.nv; ++l, ++q) {
        if (!patterns[k][q]) {
          hpos_.push_back(-1);
          continue;
        }
        uint64_t key = (static_cast<uint64_t>(g[l]) << 32) | static_cast<uint32_t>(g[j]);
        hpos_.push_back(static_cast<int>(std::lower_bound(keys.begin(), keys.end(), key) - keys.begin()));
      }
    find_product(T);
  }
  nv_.assign(nodes_.size(), NV{0, 0, 0, 0, 0, 0});
  gadj_.assign(nodes_.size(), 0.0);
  // free compile scratch
  var_memo_.clear(); var_memo_.shrink_to_fit();
  var_memo_tag_.clear(); var_memo_tag_.shrink_to_fit();
  dv_memo_.clear(); dv_memo_.shrink_to_fit();
  dv_memo_tag_.clear(); dv_memo_tag_.shrink_to_fit();
}

// Recognises a term whose root multiplies two affine forms of its variables (or squares one),
// and keeps the forms and the constant Hessian coefficients; the term then skips its tape.
void Evaluator::find_product(Term& T) {
  const TNode* nd = nodes_.data() + T.start;
  const TNode& root = nd[T.len - 1];
  if (root.op != T_MUL && root.op != T_SQR) return;
  const size_t K = static_cast<size_t>(T.nv);
  if (K * T.len > kVecLimit) return;
  // Affine form of every node of degree <= 1: a row of K coefficients and a constant.
  std::vector<double> coef(K * T.len, 0.0), c0(T.len, 0.0);
  std::vector<char> affine(T.len, 0);
  for (int i = 0; i < T.len - 1; ++i) {
    const TNode& q = nd[i];
    double* row = coef.data() + K * i;
    if (q.op == T_VAR) {
      row[q.b] = 1.0;
      affine[i] = 1;
    } else if (q.op == T_CONST) {
      c0[i] = q.c;
      affine[i] = 1;
    } else if (q.op == T_AFF) {
      const int32_t* k = aff_kid_.data() + q.a;
      const double* w = aff_w_.data() + q.a;
      affine[i] = 1;
      c0[i] = q.c;
      for (int j = 0; j < q.b && affine[i]; ++j) {
        affine[i] = affine[k[j]];
        c0[i] += w[j] * c0[k[j]];
        const double* kid = coef.data() + K * k[j];
        for (size_t v = 0; v < K; ++v) row[v] += w[j] * kid[v];
      }
    }
  }
  const int ka = root.a, kb = root.op == T_MUL ? root.b : root.a;
  if (!affine[ka] || !affine[kb]) return;
  const double* a = coef.data() + K * ka;
  const double* b = coef.data() + K * kb;
  // The constant Hessian w (a b' + b a'), on the term's pattern (which holds every nonzero of it).
  std::vector<int> hp;
  std::vector<double> hc;
  size_t pair = 0;
  for (size_t j = 0; j < K; ++j)
    for (size_t l = j; l < K; ++l, ++pair) {
      const double h = T.w * (a[j] * b[l] + a[l] * b[j]);
      if (h == 0.0) continue;
      const int at = hpos_[T.hstart + pair];
      if (at < 0) return;
      hp.push_back(at);
      hc.push_back(h);
    }
  Product P{};
  auto keep = [&](const double* row, int& start, int& count) {
    start = static_cast<int>(pvar_.size());
    for (size_t v = 0; v < K; ++v) {
      if (row[v] == 0.0) continue;
      pvar_.push_back(tvar_glob_[T.vstart + v]);
      pjpos_.push_back(T.fn < 0 ? -1 : tjpos_[T.vstart + v]);
      pw_.push_back(row[v]);
    }
    count = static_cast<int>(pvar_.size()) - start;
  };
  keep(a, P.a0, P.na);
  keep(b, P.b0, P.nb);
  P.ca = c0[ka];
  P.cb = c0[kb];
  P.h0 = static_cast<int>(hcpos_.size());
  P.nh = static_cast<int>(hp.size());
  hcpos_.insert(hcpos_.end(), hp.begin(), hp.end());
  hcoef_.insert(hcoef_.end(), hc.begin(), hc.end());
  T.product = static_cast<int>(products_.size());
  products_.push_back(P);
}

// ------------------------------------------------------------------ sweeps

void Evaluator::set_x(const double* x) {
  if (n_) std::memcpy(x_.data(), x, sizeof(double) * n_);
  ++xver_;
}

// Values and local partials of every node of a term; a product term only its root's value and
// the values of its two forms (kept as the root's partials).
void Evaluator::forward(const Term& t) {
  const TNode* nd = nodes_.data() + t.start;
  NV* r = nv_.data() + t.start;
  const double* x = x_.data();
  if (t.product >= 0) {
    const Product& P = products_[t.product];
    double va = P.ca, vb = P.cb;
    for (int k = P.a0; k < P.a0 + P.na; ++k) va += pw_[k] * x[pvar_[k]];
    for (int k = P.b0; k < P.b0 + P.nb; ++k) vb += pw_[k] * x[pvar_[k]];
    NV& o = r[t.len - 1];
    o.v = va * vb;
    o.d1a = vb;
    o.d1b = va;
    return;
  }
  for (int i = 0; i < t.len; ++i) {
    const TNode& q = nd[i];
    NV& o = r[i];
    switch (q.op) {
      case T_VAR: o.v = x[q.a]; break;
      case T_CONST: o.v = q.c; break;
      case T_AFF: {
        double s = q.c;
        const int32_t* k = aff_kid_.data() + q.a;
        const double* w = aff_w_.data() + q.a;
        for (int j = 0; j < q.b; ++j) s += w[j] * r[k[j]].v;
        o.v = s;
        break;
      }
      case T_MUL: {
        double a = r[q.a].v, b = r[q.b].v;
        o.v = a * b; o.d1a = b; o.d1b = a; o.d2aa = 0; o.d2ab = 1; o.d2bb = 0;
        break;
      }
      case T_DIV: {
        double a = r[q.a].v, b = r[q.b].v;
        double y = a / b, ib = 1.0 / b;
        o.v = y; o.d1a = ib; o.d1b = -y * ib; o.d2aa = 0; o.d2ab = -ib * ib; o.d2bb = 2 * y * ib * ib;
        break;
      }
      case T_POW: {
        double a = r[q.a].v, b = r[q.b].v;
        double y = std::pow(a, b);
        double pa1 = std::pow(a, b - 1);
        o.v = y;
        o.d1a = b * pa1;
        o.d2aa = b * (b - 1) * std::pow(a, b - 2);
        if (a > 0) {
          double la = std::log(a);
          o.d1b = y * la; o.d2ab = pa1 * (1 + b * la); o.d2bb = y * la * la;
        } else if (a == 0) {
          o.d1b = 0; o.d2ab = 0; o.d2bb = 0;
        } else {
          o.d1b = o.d2ab = o.d2bb = std::nan("");
        }
        break;
      }
      case T_ATAN2: {
        double a = r[q.a].v, b = r[q.b].v;
        double rr = a * a + b * b, ir = 1.0 / rr;
        o.v = std::atan2(a, b);
        o.d1a = b * ir; o.d1b = -a * ir;
        o.d2aa = -2 * a * b * ir * ir; o.d2ab = (a * a - b * b) * ir * ir; o.d2bb = 2 * a * b * ir * ir;
        break;
      }
      default: {
        double a = r[q.a].v, y, d1, d2;
        switch (q.op) {
          case T_SQR: y = a * a; d1 = 2 * a; d2 = 2; break;
          case T_POWC: {
            double e = q.c;
            y = std::pow(a, e);
            if (a != 0) { d1 = e * y / a; d2 = (e - 1) * d1 / a; }
            else { d1 = e * std::pow(a, e - 1); d2 = e * (e - 1) * std::pow(a, e - 2); }
            break;
          }
          case T_CPOW: y = std::pow(q.c, a); d1 = y * q.c2; d2 = d1 * q.c2; break;
          case T_ABS: y = std::fabs(a); d1 = a > 0 ? 1.0 : (a < 0 ? -1.0 : 0.0); d2 = 0; break;
          case T_SQRT: y = std::sqrt(a); d1 = 0.5 / y; d2 = -0.25 / (y * a); break;
          case T_EXP: y = std::exp(a); d1 = y; d2 = y; break;
          case T_LOG: y = std::log(a); d1 = 1.0 / a; d2 = -d1 * d1; break;
          case T_LOG10: y = std::log10(a); d1 = 1.0 / (a * 2.302585092994045684); d2 = -d1 / a; break;
          case T_SIN: y = std::sin(a); d1 = std::cos(a); d2 = -y; break;
          case T_COS: y = std::cos(a); d1 = -std::sin(a); d2 = -y; break;
          case T_TAN: y = std::tan(a); d1 = 1 + y * y; d2 = 2 * y * d1; break;
          case T_SINH: y = std::sinh(a); d1 = std::cosh(a); d2 = y; break;
          case T_COSH: y = std::cosh(a); d1 = std::sinh(a); d2 = y; break;
          case T_TANH: y = std::tanh(a); d1 = 1 - y * y; d2 = -2 * y * d1; break;
          case T_ASIN: y = std::asin(a); d1 = 1.0 / std::sqrt(1 - a * a); d2 = a * d1 * d1 * d1; break;
          case T_ACOS: y = std::acos(a); d1 = -1.0 / std::sqrt(1 - a * a); d2 = a * d1 * d1 * d1; break;
          case T_ATAN: y = std::atan(a); d1 = 1.0 / (1 + a * a); d2 = -2 * a * d1 * d1; break;
          case T_ASINH: y = std::asinh(a); d1 = 1.0 / std::sqrt(1 + a * a); d2 = -a * d1 * d1 * d1; break;
          case T_ACOSH: y = std::acosh(a); d1 = 1.0 / std::sqrt(a * a - 1); d2 = -a * d1 * d1 * d1; break;
          case T_ATANH: y = std::atanh(a); d1 = 1.0 / (1 - a * a); d2 = 2 * a * d1 * d1; break;
          default: y = d1 = d2 = 0; break;
        }
        o.v = y; o.d1a = d1; o.d2aa = d2;
        break;
      }
    }
  }
}

void Evaluator::ensure_obj() {
  if (obj_ver_ == xver_) return;
  for (int t = obj_.t0; t < obj_.t1; ++t) forward(terms_[t]);
  obj_ver_ = xver_;
}

void Evaluator::ensure_cons() {
  if (con_ver_ == xver_) return;
  for (int i = 0; i < m_; ++i)
    for (int t = cons_[i].t0; t < cons_[i].t1; ++t) forward(terms_[t]);
  con_ver_ = xver_;
}

double Evaluator::obj_value() {
  if (objno_ < 0) return 0.0;
  ensure_obj();
  double f = obj_.c0;
  const double* x = x_.data();
  for (int j = 0; j < n_; ++j) f += obj_lin_[j] * x[j];
  for (int t = obj_.t0; t < obj_.t1; ++t) {
    const Term& T = terms_[t];
    f += T.w * nv_[T.start + T.len - 1].v;
  }
  return f;
}

void Evaluator::con_values(double* c) {
  ensure_cons();
  const double* x = x_.data();
  for (int i = 0; i < m_; ++i) {
    double s = cons_[i].c0;
    for (int q = jrow_start_[i]; q < jrow_start_[i + 1]; ++q) s += jlin_[q] * x[jcol_[q]];
    for (int t = cons_[i].t0; t < cons_[i].t1; ++t) {
      const Term& T = terms_[t];
      s += T.w * nv_[T.start + T.len - 1].v;
    }
    c[i] = s;
  }
}

// First-order adjoints of a term (seed at the root), into adj[0..len).
void Evaluator::reverse(const Term& t, double seed, double* adj) {
  const TNode* nd = nodes_.data() + t.start;
  const NV* r = nv_.data() + t.start;
  std::fill(adj, adj + t.len, 0.0);
  adj[t.len - 1] = seed;
  for (int i = t.len - 1; i >= 0; --i) {
    double a = adj[i];
    if (a == 0.0) continue;
    const TNode& q = nd[i];
    switch (q.op) {
      case T_VAR: case T_CONST: break;
      case T_AFF: {
        const int32_t* k = aff_kid_.data() + q.a;
        const double* w = aff_w_.data() + q.a;
        for (int j = 0; j < q.b; ++j) adj[k[j]] += a * w[j];
        break;
      }
      default:
        adj[q.a] += a * r[i].d1a;
        if (is_binary(q.op)) adj[q.b] += a * r[i].d1b;
        break;
    }
  }
}

// The gradient of a product term, w (vb a + va b), added at out[pos[k]] for its coefficients k
// (pos: the forms' variables for the objective, their Jacobian positions for a constraint).
void Evaluator::product_gradient(const Term& t, const int* pos, double* out) const {
  const Product& P = products_[t.product];
  const NV& o = nv_[t.start + t.len - 1];
  const double wa = t.w * o.d1a, wb = t.w * o.d1b;
  for (int k = P.a0; k < P.a0 + P.na; ++k) out[pos[k]] += wa * pw_[k];
  for (int k = P.b0; k < P.b0 + P.nb; ++k) out[pos[k]] += wb * pw_[k];
}

void Evaluator::obj_grad(double* g) {
  for (int j = 0; j < n_; ++j) g[j] = obj_lin_[j];
  if (objno_ < 0) return;
  ensure_obj();
  for (int t = obj_.t0; t < obj_.t1; ++t) {
    const Term& T = terms_[t];
    if (T.product >= 0) {
      product_gradient(T, pvar_.data(), g);
      continue;
    }
    double* adj = gadj_.data() + T.start;   // kept: the Hessian at this point reuses them
    reverse(T, T.w, adj);
    for (int q = 0; q < T.nv; ++q) g[tvar_glob_[T.vstart + q]] += adj[tvar_slot_[T.vstart + q]];
  }
  obj_adj_ver_ = xver_;
}

void Evaluator::jac_values(double* v) {
  ensure_cons();
  std::copy(jlin_.begin(), jlin_.end(), v);
  for (int i = 0; i < m_; ++i)
    for (int t = cons_[i].t0; t < cons_[i].t1; ++t) {
      const Term& T = terms_[t];
      if (T.product >= 0) {
        product_gradient(T, pjpos_.data(), v);
        continue;
      }
      double* adj = gadj_.data() + T.start;
      reverse(T, T.w, adj);
      for (int q = 0; q < T.nv; ++q) v[tjpos_[T.vstart + q]] += adj[tvar_slot_[T.vstart + q]];
    }
  con_adj_ver_ = xver_;
}

void Evaluator::hess_values(double obj_factor, const double* lambda, double* v) {
  std::fill(v, v + hrow_.size(), 0.0);
  if (objno_ >= 0 && obj_factor != 0.0) ensure_obj();
  if (m_ > 0) ensure_cons();
  double* tn = tan_.data();
  double* sa = sadj_.data();
  for (const Term& T : terms_) {
    if (!T.nonlinear) continue;
    if (T.fn < 0 && objno_ < 0) continue;
    // First-order adjoints seeded with mu = multiplier * coefficient: those of the gradient or
    // Jacobian at this point (seeded with the coefficient) times the multiplier, else a new sweep.
    const double lam = T.fn < 0 ? obj_factor : lambda[T.fn];
    if (lam == 0.0) continue;
    if (T.product >= 0) {
      const Product& P = products_[T.product];
      for (int h = P.h0; h < P.h0 + P.nh; ++h) v[hcpos_[h]] += lam * hcoef_[h];
      continue;
    }
    const double* A;
    if ((T.fn < 0 ? obj_adj_ver_ : con_adj_ver_) == xver_) {
      A = gadj_.data() + T.start;
    } else {
      reverse(T, T.w, adj_.data());
      A = adj_.data();
    }
    const TNode* nd = nodes_.data() + T.start;
    const NV* r = nv_.data() + T.start;
    const int* slots = tvar_slot_.data() + T.vstart;
    const int* hp = hpos_.data() + T.hstart;
    const int L = T.len;
    const int K = T.nv;
    if (static_cast<size_t>(L) * K <= kVecLimit) {
      // Vector mode: all K tangent directions in one forward and one reverse sweep.
      double* tv = vtan_.data();
      double* sv = vsadj_.data();
      std::fill(tv, tv + static_cast<size_t>(L) * K, 0.0);
      std::fill(sv, sv + static_cast<size_t>(L) * K, 0.0);
      for (int i = 0; i < L; ++i) {
        const TNode& q = nd[i];
        double* ti = tv + static_cast<size_t>(i) * K;
        switch (q.op) {
          case T_VAR: ti[q.b] = 1.0; break;
          case T_CONST: break;
          case T_AFF: {
            const int32_t* k = aff_kid_.data() + q.a;
            const double* w = aff_w_.data() + q.a;
            for (int jj = 0; jj < q.b; ++jj) {
              const double* tk = tv + static_cast<size_t>(k[jj]) * K;
              const double wj = w[jj];
              for (int d = 0; d < K; ++d) ti[d] += wj * tk[d];
            }
            break;
          }
          default: {
            const double* ta = tv + static_cast<size_t>(q.a) * K;
            const double da = r[i].d1a;
            if (is_binary(q.op)) {
              const double* tb = tv + static_cast<size_t>(q.b) * K;
              const double db = r[i].d1b;
              for (int d = 0; d < K; ++d) ti[d] = da * ta[d] + db * tb[d];
            } else {
              for (int d = 0; d < K; ++d) ti[d] = da * ta[d];
            }
            break;
          }
        }
      }
      for (int i = L - 1; i >= 0; --i) {
        const TNode& q = nd[i];
        const double* si = sv + static_cast<size_t>(i) * K;
        switch (q.op) {
          case T_VAR: case T_CONST: break;
          case T_AFF: {
            const int32_t* k = aff_kid_.data() + q.a;
            const double* w = aff_w_.data() + q.a;
            for (int jj = 0; jj < q.b; ++jj) {
              double* sk = sv + static_cast<size_t>(k[jj]) * K;
              const double wj = w[jj];
              for (int d = 0; d < K; ++d) sk[d] += wj * si[d];
            }
            break;
          }
          default: {
            const NV& o = r[i];
            const double ai = lam * A[i];
            double* sa_ = sv + static_cast<size_t>(q.a) * K;
            const double* ta = tv + static_cast<size_t>(q.a) * K;
            if (is_binary(q.op)) {
              double* sb_ = sv + static_cast<size_t>(q.b) * K;
              const double* tb = tv + static_cast<size_t>(q.b) * K;
              const double aaa = ai * o.d2aa, aab = ai * o.d2ab, abb = ai * o.d2bb;
              for (int d = 0; d < K; ++d) {
                const double x = ta[d], y = tb[d], sd = si[d];
                sa_[d] += sd * o.d1a + aaa * x + aab * y;
                sb_[d] += sd * o.d1b + aab * x + abb * y;
              }
            } else {
              const double aaa = ai * o.d2aa;
              for (int d = 0; d < K; ++d) sa_[d] += si[d] * o.d1a + aaa * ta[d];
            }
            break;
          }
        }
      }
      for (int j = 0; j < K; ++j)
        for (int l = j; l < K; ++l, ++hp)
          if (*hp >= 0) v[*hp] += sv[static_cast<size_t>(slots[l]) * K + j];
      continue;
    }
    for (int j = 0; j < T.nv; ++j) {
      const int s0 = slots[j];
      // tangent sweep in direction e_j (nodes before s0 cannot depend on it)
      std::fill(tn, tn + L, 0.0);
      tn[s0] = 1.0;
      for (int i = s0 + 1; i < L; ++i) {
        const TNode& q = nd[i];
        switch (q.op) {
          case T_VAR: case T_CONST: break;
          case T_AFF: {
            const int32_t* k = aff_kid_.data() + q.a;
            const double* w = aff_w_.data() + q.a;
            double s = 0;
            for (int jj = 0; jj < q.b; ++jj) s += w[jj] * tn[k[jj]];
            tn[i] = s;
            break;
          }
          default:
            if (is_binary(q.op)) tn[i] = r[i].d1a * tn[q.a] + r[i].d1b * tn[q.b];
            else tn[i] = r[i].d1a * tn[q.a];
            break;
        }
      }
      // second-order adjoint sweep
      std::fill(sa, sa + L, 0.0);
      for (int i = L - 1; i >= 0; --i) {
        const TNode& q = nd[i];
        double si = sa[i];
        switch (q.op) {
          case T_VAR: case T_CONST: break;
          case T_AFF: {
            if (si == 0.0) break;
            const int32_t* k = aff_kid_.data() + q.a;
            const double* w = aff_w_.data() + q.a;
            for (int jj = 0; jj < q.b; ++jj) sa[k[jj]] += si * w[jj];
            break;
          }
          default: {
            const NV& o = r[i];
            double ai = lam * A[i];
            if (is_binary(q.op)) {
              double ta = tn[q.a], tb = tn[q.b];
              sa[q.a] += si * o.d1a + ai * (o.d2aa * ta + o.d2ab * tb);
              sa[q.b] += si * o.d1b + ai * (o.d2ab * ta + o.d2bb * tb);
            } else {
              sa[q.a] += si * o.d1a + ai * o.d2aa * tn[q.a];
            }
            break;
          }
        }
      }
      for (int l = j; l < T.nv; ++l, ++hp)
        if (*hp >= 0) v[*hp] += sa[slots[l]];
    }
  }
}

}  // namespace nlsolve
