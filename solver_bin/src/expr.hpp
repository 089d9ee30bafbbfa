// expr.hpp - evaluation of a read .nl problem: values, exact gradient, sparse Jacobian and
// sparse Hessian of the Lagrangian (lower triangle).
//
// Method (see solver_bin/README.md): every objective and constraint is split at its top-level
// sums (plus, minus, neg, sumlist, multiplication/division by a constant, and the affine part
// of defined variables) into a constant, a linear part and a list of nonlinear "terms".  Each
// term is compiled once into a flat tape (a topologically ordered array of nodes) in which
// defined variables are shared subexpressions (computed once per tape).  A forward sweep
// computes values and the local first and second partials of every node; a reverse sweep
// gives the term's gradient; forward-over-reverse (one tangent sweep plus one second-order
// adjoint sweep per variable of the term) gives the term's Hessian.  Terms are small in
// practice (partially separable functions); the Hessian sparsity is the union of the terms'
// structural patterns (which pairs of a term's variables a second derivative can join), computed
// once, so that (x + y) * z declares (x,z) and (y,z) but not (x,x), (y,y) or (x,y), as ASL does.
//
// A term that is the product of two affine forms, (ca + a.x) * (cb + b.x), or the square of one,
// is the commonest term of a collocation model (a duration times a state, a dual times an
// interpolated state).  It skips the tape: its value and gradient come from the two forms, and
// its Hessian a b' + b a' is constant, so the Hessian adds lambda times coefficients kept once.
#pragma once
#include <cstdint>
#include <vector>

#include "problem.hpp"

namespace nlsolve {

class Evaluator {
 public:
  // How the Hessian sparsity is declared: each term's structural pattern (as ASL), or the dense
  // block of each term's variables (the entries the pattern leaves out are zero; ldlt, which
  // chooses its pivot order once without pivoting, finds partners for zero diagonals among them).
  enum class HessianPattern { structural, term_blocks };

  // objno: 0-based objective to use, or -1 for none (feasibility problem).
  Evaluator(const Problem& p, int objno, HessianPattern pattern = HessianPattern::structural);

  int n() const { return n_; }
  int m() const { return m_; }
  int objno() const { return objno_; }

  // Sets the point all evaluations below refer to (copies x).
  void set_x(const double* x);

  // Objective value in the file's own sense (not negated for maximisation).
  double obj_value();
  void obj_grad(double* g);            // dense, length n
  void con_values(double* c);          // bodies, length m
  void jac_values(double* v);          // in the order of jac_row()/jac_col()
  // sum_i lambda[i] * hess(c_i) + obj_factor * hess(f), lower triangle, in hess_row/col order.
  void hess_values(double obj_factor, const double* lambda, double* v);

  const std::vector<int>& jac_row() const { return jrow_; }
  const std::vector<int>& jac_col() const { return jcol_; }
  const std::vector<int>& hess_row() const { return hrow_; }
  const std::vector<int>& hess_col() const { return hcol_; }

  size_t tape_nodes() const { return nodes_.size(); }
  size_t n_terms() const { return terms_.size(); }
  size_t n_product_terms() const { return products_.size(); }

  enum Op : uint8_t {
    T_VAR, T_CONST, T_AFF,
    T_MUL, T_DIV, T_POW, T_ATAN2,                        // binary
    T_SQR, T_POWC, T_CPOW, T_ABS, T_SQRT, T_EXP, T_LOG, T_LOG10, T_SIN, T_COS, T_TAN,
    T_SINH, T_COSH, T_TANH, T_ASIN, T_ACOS, T_ATAN, T_ASINH, T_ACOSH, T_ATANH  // unary
  };

 private:
  struct TNode {
    uint8_t op;
    int32_t a, b;   // children (slots relative to the term start); T_VAR: a = variable;
                    // T_AFF: a = offset in aff_kid_/aff_w_, b = count
    double c;       // T_CONST value, T_POWC exponent, T_CPOW base, T_AFF constant
    double c2;      // T_CPOW: log(base)
  };
  struct NV {       // value and local partials of a node at the current point
    double v, d1a, d1b, d2aa, d2ab, d2bb;
  };
  struct Term {
    int fn;          // -1 objective, else constraint index
    double w;        // coefficient of the term in its function
    int start, len;  // node range
    int vstart, nv;  // local variables: tvar_slot_/tvar_glob_ [vstart, vstart+nv), sorted by variable
    int hstart;      // Hessian positions of the nv*(nv+1)/2 pairs, at hpos_[hstart...] (-1: structural zero)
    bool nonlinear;  // false when the tape is affine (no Hessian contribution)
    int product;     // >= 0: index in products_ (the term skips its tape), else -1
  };
  struct Product {   // (ca + sum pw_[a0..] x[pvar_[a0..]]) * (cb + sum over [b0, b0+nb)), as w * va * vb
    int a0, na, b0, nb;
    double ca, cb;
    int h0, nh;      // constant Hessian: lambda * hcoef_[h0..] added at hpos of hcpos_[h0..]
  };
  struct Func {      // one objective or constraint
    double c0 = 0;
    int t0 = 0, t1 = 0;   // its terms
  };

  void build(const Problem& p);
  std::vector<char> hessian_pattern(const Term& t) const;
  void compile_term(const Problem& p, int fn, int root, double w);
  int emit(const TNode& t);
  int emit_op(int op, const int* s, int ns);
  void forward(const Term& t);
  void find_product(Term& t);
  void product_gradient(const Term& t, const int* pos, double* out) const;
  void ensure_obj();
  void ensure_cons();
  void reverse(const Term& t, double seed, double* adj);

  int n_ = 0, m_ = 0, objno_ = -1;
  HessianPattern pattern_ = HessianPattern::structural;
  std::vector<TNode> nodes_;
  std::vector<NV> nv_;
  std::vector<int32_t> aff_kid_;
  std::vector<double> aff_w_;
  std::vector<Term> terms_;
  std::vector<int> tvar_slot_, tvar_glob_;
  std::vector<int> tjpos_;     // per local var of a constraint term: Jacobian position
  std::vector<int> hpos_;
  std::vector<Product> products_;
  std::vector<int> pvar_, pjpos_;   // per coefficient of a product's form: variable, Jacobian position
  std::vector<double> pw_;
  std::vector<int> hcpos_;
  std::vector<double> hcoef_;
  Func obj_;
  std::vector<Func> cons_;
  std::vector<double> obj_lin_;   // dense objective linear coefficients
  std::vector<int> jrow_, jcol_;
  std::vector<double> jlin_;      // linear Jacobian values (constant)
  std::vector<int> jrow_start_;   // CSR row starts into the Jacobian arrays
  std::vector<double> clin_sum_tmp_;
  std::vector<int> hrow_, hcol_;
  size_t maxlen_ = 0;
  std::vector<double> x_;
  uint64_t xver_ = 0, obj_ver_ = ~0ull, con_ver_ = ~0ull;
  uint64_t obj_adj_ver_ = ~0ull, con_adj_ver_ = ~0ull;   // point of the adjoints kept in gadj_
  std::vector<double> gadj_;                              // per node: adjoint seeded with the term's coefficient
  std::vector<double> adj_, tan_, sadj_;
  static constexpr size_t kVecLimit = 1u << 18;   // nodes x directions for the vector-mode Hessian
  std::vector<double> vtan_, vsadj_;

  // compile scratch
  std::vector<int> var_memo_, dv_memo_;
  std::vector<int> var_memo_tag_, dv_memo_tag_;
  int memo_tag_ = 0;
  int term_start_ = 0;
  std::vector<std::pair<int, int>> term_vars_;
};

}  // namespace nlsolve
