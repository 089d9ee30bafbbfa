// tnlp.cpp - see tnlp.hpp.  Each method only translates between Ipopt and the Evaluator.
#include "tnlp.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace nlsolve {

using namespace Ipopt;

namespace {
struct Timer {
  double& acc;
  long& cnt;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  Timer(double& a, long& c) : acc(a), cnt(c) {}
  ~Timer() {
    acc += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++cnt;
  }
};
const double kBig = 1e20;   // Ipopt treats |bound| >= 1e19 as infinite
double clip(double b) { return b > kBig ? kBig : (b < -kBig ? -kBig : b); }

// After a stop request evaluations go on this long, so that Ipopt can end the iteration and stop
// in intermediate_callback with its iterate and multipliers; only a longer iteration (a long line
// search, the restoration phase) is cut short by refusing evaluations.
const double kEvalRefusalDelay = 0.3;
}  // namespace

NlTNLP::NlTNLP(const Problem& p, Evaluator& ev, double sign, StopState& stop, LastPoint& last,
               EvalStats& st, SolveResult& res)
    : p_(p), ev_(ev), sign_(sign), stop_(stop), last_(last), st_(st), res_(res), duals_(p.m) {}

bool NlTNLP::must_stop(double delay) {
  if (!stop_.requested() || stop_.seconds_since_request() < delay) return false;
  res_.stopped = stop_.reason();
  return true;
}

bool NlTNLP::evaluation_error(const char* what, Index index, double value) {
  // the watchdog may own the .sol already: then it ends the process, with the last point
  if (!halt_on_error_ || !stop_.claim_sol()) return false;
  std::fflush(stdout);
  char shown[32];
  if (std::isnan(value)) std::snprintf(shown, sizeof shown, "nan");
  else std::snprintf(shown, sizeof shown, "%g", value);
  if (index >= 0) std::fprintf(stderr, "\nipopt: can't evaluate %s %d: %s (halt_on_ampl_error=yes)\n", what, index, shown);
  else std::fprintf(stderr, "\nipopt: can't evaluate %s: %s (halt_on_ampl_error=yes)\n", what, shown);
  std::fflush(stderr);
  std::_Exit(1);
}

bool NlTNLP::all_finite(const char* what, Index count, const Number* values) {
  for (Index i = 0; i < count; ++i)
    if (!std::isfinite(values[i])) return evaluation_error(what, i, values[i]);
  return true;
}

void NlTNLP::point(const Number* x, bool new_x) {
  if (new_x || !have_x_) {
    ev_.set_x(x);
    last_.set_primal(x);
    have_x_ = true;
  }
}

bool NlTNLP::get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                          IndexStyleEnum& index_style) {
  n = ev_.n();
  m = ev_.m();
  nnz_jac_g = static_cast<Index>(ev_.jac_row().size());
  nnz_h_lag = static_cast<Index>(ev_.hess_row().size());
  index_style = C_STYLE;
  return true;
}

bool NlTNLP::get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) {
  for (Index j = 0; j < n; ++j) {
    x_l[j] = clip(p_.xl[j]);
    x_u[j] = clip(p_.xu[j]);
  }
  for (Index i = 0; i < m; ++i) {
    g_l[i] = clip(p_.gl[i]);
    g_u[i] = clip(p_.gu[i]);
  }
  return true;
}

bool NlTNLP::get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L,
                                Number* z_U, Index m, bool init_lambda, Number* lambda) {
  if (init_x)
    for (Index j = 0; j < n; ++j) x[j] = p_.x0[j];
  if (init_z) initial_bound_multipliers(z_L, z_U);
  if (init_lambda)   // .nl duals are in AMPL's sign convention (see README)
    for (Index i = 0; i < m; ++i) lambda[i] = ampl_dual(p_.y0[i], sign_);
  return true;
}

// From the ipopt_zL_in / ipopt_zU_in variable suffixes (0 where they list nothing).
void NlTNLP::initial_bound_multipliers(Number* z_L, Number* z_U) const {
  std::vector<double> zl = dense_values(find_suffix(p_.suffixes, "ipopt_zL_in", SUFFIX_VAR), p_.n);
  std::vector<double> zu = dense_values(find_suffix(p_.suffixes, "ipopt_zU_in", SUFFIX_VAR), p_.n);
  for (int j = 0; j < p_.n; ++j) {
    z_L[j] = ampl_zL(zl[j], sign_);
    z_U[j] = ampl_zU(zu[j], sign_);
  }
}

namespace {
// A scaling_factor suffix as factors, 1 where it lists none or a non-positive value (ASL's rule).
bool scaling_factors(const Problem& p, int target, int count, Number* out) {
  const Suffix* s = find_suffix(p.suffixes, "scaling_factor", target);
  if (!s) return false;
  std::vector<double> v = dense_values(s, count);
  for (int i = 0; i < count; ++i) out[i] = v[i] > 0 ? v[i] : 1.0;
  return true;
}
}  // namespace

bool NlTNLP::get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling,
                                    bool& use_g_scaling, Index m, Number* g_scaling) {
  obj_scaling = 1.0;
  if (ev_.objno() >= 0) {
    std::vector<double> objective(p_.nobj, 1.0);
    if (scaling_factors(p_, SUFFIX_OBJ, p_.nobj, objective.data())) obj_scaling = objective[ev_.objno()];
  }
  use_x_scaling = scaling_factors(p_, SUFFIX_VAR, n, x_scaling);
  use_g_scaling = scaling_factors(p_, SUFFIX_CON, m, g_scaling);
  return true;
}

bool NlTNLP::eval_f(Index, const Number* x, bool new_x, Number& obj_value) {
  Timer t(st_.t_f, st_.n_f);
  if (must_stop(kEvalRefusalDelay)) return false;   // ends a long line search too
  point(x, new_x);
  obj_value = sign_ * ev_.obj_value();
  return std::isfinite(obj_value) || evaluation_error("the objective", -1, sign_ * obj_value);
}

bool NlTNLP::eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) {
  Timer t(st_.t_grad, st_.n_grad);
  point(x, new_x);
  ev_.obj_grad(grad_f);
  if (sign_ < 0)
    for (Index j = 0; j < n; ++j) grad_f[j] = -grad_f[j];
  return !halt_on_error_ || all_finite("the objective's gradient, entry", n, grad_f);
}

bool NlTNLP::eval_g(Index, const Number* x, bool new_x, Index m, Number* g) {
  Timer t(st_.t_g, st_.n_g);
  if (must_stop(kEvalRefusalDelay)) return false;
  point(x, new_x);
  ev_.con_values(g);
  return all_finite("constraint", m, g);   // a domain error (log of a negative, ...) is an evaluation error
}

bool NlTNLP::eval_jac_g(Index, const Number* x, bool new_x, Index, Index nele_jac, Index* iRow,
                        Index* jCol, Number* values) {
  if (!values) {
    const auto& r = ev_.jac_row();
    const auto& c = ev_.jac_col();
    for (Index k = 0; k < nele_jac; ++k) {
      iRow[k] = r[k];
      jCol[k] = c[k];
    }
    return true;
  }
  Timer t(st_.t_jac, st_.n_jac);
  point(x, new_x);
  ev_.jac_values(values);
  return !halt_on_error_ || all_finite("the Jacobian, entry", nele_jac, values);
}

bool NlTNLP::eval_h(Index, const Number* x, bool new_x, Number obj_factor, Index,
                    const Number* lambda, bool, Index nele_hess, Index* iRow, Index* jCol,
                    Number* values) {
  if (!values) {
    const auto& r = ev_.hess_row();
    const auto& c = ev_.hess_col();
    for (Index k = 0; k < nele_hess; ++k) {
      iRow[k] = r[k];
      jCol[k] = c[k];
    }
    return true;
  }
  Timer t(st_.t_hess, st_.n_hess);
  point(x, new_x);
  for (size_t i = 0; i < duals_.size(); ++i) duals_[i] = ampl_dual(lambda[i], sign_);
  last_.set_duals(duals_.data());
  ev_.hess_values(sign_ * obj_factor, lambda, values);
  return true;
}

bool NlTNLP::intermediate_callback(AlgorithmMode, Index iter, Number, Number, Number, Number,
                                   Number, Number, Number, Number, Index, const IpoptData*,
                                   IpoptCalculatedQuantities*) {
  st_.iterations = iter;
  return !must_stop(0.0);
}

void NlTNLP::finalize_solution(SolverReturn status, Index n, const Number* x, const Number* z_L,
                               const Number* z_U, Index m, const Number*, const Number* lambda,
                               Number obj_value, const IpoptData*, IpoptCalculatedQuantities*) {
  res_.finalized = true;
  res_.status = status;
  res_.x.assign(x, x + n);
  res_.lambda.assign(lambda, lambda + m);
  res_.has_bound_multipliers = z_L && z_U;
  if (res_.has_bound_multipliers) {
    res_.z_L.assign(z_L, z_L + n);
    res_.z_U.assign(z_U, z_U + n);
  }
  res_.obj = sign_ * obj_value;
}

}  // namespace nlsolve
