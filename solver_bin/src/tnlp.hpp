// tnlp.hpp - the Ipopt TNLP: thin methods that hand over to the Evaluator.
#pragma once
#include <vector>

#include "IpTNLP.hpp"
#include "expr.hpp"
#include "problem.hpp"
#include "watchdog.hpp"

namespace nlsolve {

// AMPL's signs for multipliers, those of Ipopt's own AMPL driver (AmplTNLP).  sign is +1 when
// minimising and -1 when maximising (Ipopt minimises sign * f), so sign * sign = 1 and each
// conversion is its own inverse.
inline double ampl_dual(double lambda, double sign) { return -sign * lambda; }   // constraint dual
inline double ampl_zL(double z_L, double sign) { return sign * z_L; }            // ipopt_zL_out/_in
inline double ampl_zU(double z_U, double sign) { return -sign * z_U; }           // ipopt_zU_out/_in

struct EvalStats {
  double t_f = 0, t_g = 0, t_grad = 0, t_jac = 0, t_hess = 0;
  long n_f = 0, n_g = 0, n_grad = 0, n_jac = 0, n_hess = 0;
  int iterations = 0;
  double total() const { return t_f + t_g + t_grad + t_jac + t_hess; }
};

struct SolveResult {
  bool finalized = false;
  Ipopt::SolverReturn status = Ipopt::UNASSIGNED;
  StopReason stopped = StopReason::none;   // a stop request a callback obeyed
  std::vector<double> x, lambda;           // Ipopt's multipliers (Ipopt sign)
  bool has_bound_multipliers = false;
  std::vector<double> z_L, z_U;            // Ipopt's bound multipliers (Ipopt sign, >= 0)
  double obj = 0;                          // in the file's sense
};

class NlTNLP : public Ipopt::TNLP {
 public:
  // sign: +1 minimise, -1 maximise (Ipopt always minimises sign * f).  The callbacks refuse to
  // go on once `stop` is requested, and record every point they see in `last`.
  NlTNLP(const Problem& p, Evaluator& ev, double sign, StopState& stop, LastPoint& last,
         EvalStats& st, SolveResult& res);
  // halt_on_ampl_error=yes: an evaluation error ends the process at once (see evaluation_error).
  void halt_on_evaluation_error(bool halt) { halt_on_error_ = halt; }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override;
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override;
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z,
                          Ipopt::Number* z_L, Ipopt::Number* z_U, Ipopt::Index m,
                          bool init_lambda, Ipopt::Number* lambda) override;
  // From the scaling_factor suffixes, as Ipopt's own AMPL driver reads them; Ipopt asks for them
  // with nlp_scaling_method=user-scaling.
  bool get_scaling_parameters(Ipopt::Number& obj_scaling, bool& use_x_scaling, Ipopt::Index n,
                              Ipopt::Number* x_scaling, bool& use_g_scaling, Ipopt::Index m,
                              Ipopt::Number* g_scaling) override;
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number& obj_value) override;
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number* grad_f) override;
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Number* g) override;
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
                  Ipopt::Index nele_jac, Ipopt::Index* iRow, Ipopt::Index* jCol,
                  Ipopt::Number* values) override;
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor,
              Ipopt::Index m, const Ipopt::Number* lambda, bool new_lambda, Ipopt::Index nele_hess,
              Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override;
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Ipopt::Index iter, Ipopt::Number obj_value,
                             Ipopt::Number inf_pr, Ipopt::Number inf_du, Ipopt::Number mu,
                             Ipopt::Number d_norm, Ipopt::Number regularization_size,
                             Ipopt::Number alpha_du, Ipopt::Number alpha_pr, Ipopt::Index ls_trials,
                             const Ipopt::IpoptData* ip_data,
                             Ipopt::IpoptCalculatedQuantities* ip_cq) override;
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number* g, const Ipopt::Number* lambda, Ipopt::Number obj_value,
                         const Ipopt::IpoptData* ip_data,
                         Ipopt::IpoptCalculatedQuantities* ip_cq) override;

 private:
  void point(const Ipopt::Number* x, bool new_x);
  bool must_stop(double delay);   // a stop was requested `delay` seconds ago (recorded in res_.stopped)
  void initial_bound_multipliers(Ipopt::Number* z_L, Ipopt::Number* z_U) const;
  // A value that is not finite: false for Ipopt to cut the step, or, with halt_on_error_, the
  // message and exit status 1 without a .sol that ASL gives in Ipopt's own driver.
  bool evaluation_error(const char* what, Ipopt::Index index, double value);
  bool all_finite(const char* what, Ipopt::Index count, const Ipopt::Number* values);
  const Problem& p_;
  Evaluator& ev_;
  double sign_;
  StopState& stop_;
  LastPoint& last_;
  EvalStats& st_;
  SolveResult& res_;
  bool have_x_ = false;
  bool halt_on_error_ = false;
  std::vector<double> duals_;   // eval_h's multipliers in AMPL's sign, for last_
};

}  // namespace nlsolve
