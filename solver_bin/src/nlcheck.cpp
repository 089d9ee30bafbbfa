// nlcheck.cpp - reads an .nl file and evaluates everything once at its starting point, without
// Ipopt.  Used by the sanitizer test (built with ASan/UBSan) and for quick checks:
//   nlcheck file.nl   -> one JSON line {"n","m","f","g","grad_norm","jac_sum","hess_sum"}, exit 0
//                        or one error line on stderr, exit 2
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "expr.hpp"
#include "nl_reader.hpp"

using namespace nlsolve;

namespace {
// Central differences of f and g and of the gradient/Jacobian (for the Hessian) at x0 clipped into
// the bounds; prints the largest relative errors.
void fd_check(const Problem& p, const char* name) {
  Evaluator ev(p, p.nobj > 0 ? 0 : -1);
  std::vector<double> x(p.x0);
  for (int j = 0; j < p.n; ++j) x[j] = std::min(std::max(x[j], p.xl[j]), p.xu[j]);
  auto rel = [](double a, double b) { return std::fabs(a - b) / std::max({1.0, std::fabs(a), std::fabs(b)}); };
  ev.set_x(x.data());
  std::vector<double> grad(p.n), jac(ev.jac_row().size()), hess(ev.hess_row().size()), lam(p.m, 1.0);
  ev.obj_grad(grad.data());
  ev.jac_values(jac.data());
  ev.hess_values(1.0, lam.data(), hess.data());
  // dense Lagrangian Hessian from the sparse lower triangle
  double eg = 0, ej = 0, eh = 0;
  int wg = -1, wj = -1, wh = -1;
  std::vector<double> gp(p.m), gm(p.m), gradp(p.n), gradm(p.n), jp(jac.size()), jm(jac.size());
  for (int j = 0; j < p.n; ++j) {
    double h = 1e-6 * std::max(1.0, std::fabs(x[j]));
    double xj = x[j];
    x[j] = xj + h; ev.set_x(x.data());
    double fp = ev.obj_value(); ev.con_values(gp.data()); ev.obj_grad(gradp.data()); ev.jac_values(jp.data());
    x[j] = xj - h; ev.set_x(x.data());
    double fm = ev.obj_value(); ev.con_values(gm.data()); ev.obj_grad(gradm.data()); ev.jac_values(jm.data());
    x[j] = xj;
    double e = rel(grad[j], (fp - fm) / (2 * h));
    if (e > eg) { eg = e; wg = j; }
    for (size_t k = 0; k < jac.size(); ++k)
      if (ev.jac_col()[k] == j) {
        int i = ev.jac_row()[k];
        double e2 = rel(jac[k], (gp[i] - gm[i]) / (2 * h));
        if (e2 > ej) { ej = e2; wj = static_cast<int>(k); }
      }
    // column j of the Lagrangian Hessian: d/dx_j (grad f + sum_i J_i)
    std::vector<double> col(p.n, 0.0);
    for (int l = 0; l < p.n; ++l) col[l] = (gradp[l] - gradm[l]) / (2 * h);
    for (size_t k = 0; k < jac.size(); ++k) col[ev.jac_col()[k]] += (jp[k] - jm[k]) / (2 * h);
    for (size_t k = 0; k < hess.size(); ++k) {
      int r = ev.hess_row()[k], c = ev.hess_col()[k];
      if (c == j) {
        double e3 = rel(hess[k], col[r]);
        if (e3 > eh) { eh = e3; wh = static_cast<int>(k); }
      }
    }
  }
  std::printf("%s grad_err %.3e (var %d) jac_err %.3e (entry %d) hess_err %.3e (entry %d)\n", name, eg, wg,
              ej, wj, eh, wh);
}

// Times repeated evaluations at x0 (each after set_x, as after a new Ipopt iterate).
void bench_eval(const Problem& p, const char* name) {
  Evaluator ev(p, p.nobj > 0 ? 0 : -1);
  std::vector<double> x(p.x0), g(p.m), grad(p.n), jac(ev.jac_row().size()), hess(ev.hess_row().size()), lam(p.m, 1.0);
  double t[5] = {0, 0, 0, 0, 0};
  const int R = 20;
  for (int r = 0; r < R; ++r) {
    x[0] += 1e-12;
    auto c0 = std::chrono::steady_clock::now();
    ev.set_x(x.data());
    volatile double f = ev.obj_value();
    (void)f;
    auto c1 = std::chrono::steady_clock::now();
    ev.con_values(g.data());
    auto c2 = std::chrono::steady_clock::now();
    ev.obj_grad(grad.data());
    auto c3 = std::chrono::steady_clock::now();
    ev.jac_values(jac.data());
    auto c4 = std::chrono::steady_clock::now();
    ev.hess_values(1.0, lam.data(), hess.data());
    auto c5 = std::chrono::steady_clock::now();
    auto d = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    t[0] += d(c0, c1); t[1] += d(c1, c2); t[2] += d(c2, c3); t[3] += d(c3, c4); t[4] += d(c4, c5);
  }
  std::printf("%s nodes %zu terms %zu  per call (ms): f %.3f g %.3f grad %.3f jac %.3f hess %.3f\n", name,
              ev.tape_nodes(), ev.n_terms(), 1e3 * t[0] / R, 1e3 * t[1] / R, 1e3 * t[2] / R, 1e3 * t[3] / R,
              1e3 * t[4] / R);
}

void num(double v) {
  if (std::isfinite(v)) std::printf("%.17g", v);
  else std::printf("null");
}

// JSON with f, g, the gradient, the Jacobian and the Lagrangian Hessian (all multipliers 1, lower
// triangle) at the file's x0, for comparison with another AD tool.
void dump_derivs(const Problem& p) {
  Evaluator ev(p, p.nobj > 0 ? 0 : -1);
  ev.set_x(p.x0.data());
  std::vector<double> g(p.m), grad(p.n), jac(ev.jac_row().size()), hess(ev.hess_row().size()), lam(p.m, 1.0);
  // The Hessian twice: before the gradient/Jacobian (its own first-order sweep) and after them
  // (reusing their adjoints); both must agree.
  std::vector<double> hess0(hess.size());
  ev.hess_values(1.0, lam.data(), hess0.data());
  double f = ev.obj_value();
  ev.con_values(g.data());
  ev.obj_grad(grad.data());
  ev.jac_values(jac.data());
  ev.hess_values(1.0, lam.data(), hess.data());
  for (size_t k = 0; k < hess.size(); ++k)
    if (!(std::fabs(hess[k] - hess0[k]) <= 1e-13 * std::max(1.0, std::fabs(hess[k]))) &&
        !(std::isnan(hess[k]) && std::isnan(hess0[k]))) {
      std::fprintf(stderr, "nlcheck: Hessian entry %zu differs with and without reused adjoints: %.17g %.17g\n",
                   k, hess0[k], hess[k]);
      std::exit(3);
    }
  std::printf("{\"f\": ");
  num(f);
  std::printf(", \"g\": [");
  for (int i = 0; i < p.m; ++i) { if (i) std::printf(","); num(g[i]); }
  std::printf("], \"grad\": [");
  for (int j = 0; j < p.n; ++j) { if (j) std::printf(","); num(grad[j]); }
  std::printf("], \"jac\": [");
  for (size_t k = 0; k < jac.size(); ++k) {
    std::printf("%s[%d,%d,", k ? "," : "", ev.jac_row()[k], ev.jac_col()[k]);
    num(jac[k]);
    std::printf("]");
  }
  std::printf("], \"hess\": [");
  for (size_t k = 0; k < hess.size(); ++k) {
    std::printf("%s[%d,%d,", k ? "," : "", ev.hess_row()[k], ev.hess_col()[k]);
    num(hess[k]);
    std::printf("]");
  }
  std::printf("]}\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: nlcheck file.nl\n");
    return 1;
  }
  int status = 0;
  bool fd = false, derivs = false, bench = false;
  for (int a = 1; a < argc; ++a) {
    if (std::string(argv[a]) == "--fd") {
      fd = true;
      continue;
    }
    if (std::string(argv[a]) == "--bench") {
      bench = true;
      continue;
    }
    if (std::string(argv[a]) == "--derivs") {
      derivs = true;
      continue;
    }
    try {
      Problem p = read_nl_file(argv[a]);
      if (fd) {
        fd_check(p, argv[a]);
        continue;
      }
      if (derivs) {
        dump_derivs(p);
        continue;
      }
      if (bench) {
        bench_eval(p, argv[a]);
        continue;
      }
      Evaluator ev(p, p.nobj > 0 ? 0 : -1);
      ev.set_x(p.x0.data());
      std::vector<double> g(p.m), grad(p.n), jac(ev.jac_row().size()), hess(ev.hess_row().size());
      std::vector<double> lam(p.m, 1.0);
      double f = ev.obj_value();
      ev.con_values(g.data());
      ev.obj_grad(grad.data());
      ev.jac_values(jac.data());
      ev.hess_values(1.0, lam.data(), hess.data());
      double gn = 0, js = 0, hs = 0;
      for (double v : grad) gn += v * v;
      for (double v : jac) js += v;
      for (double v : hess) hs += v;
      std::printf("{\"file\": \"%s\", \"n\": %d, \"m\": %d, \"f\": %.17g, \"g\": [", argv[a], p.n, p.m, f);
      for (int i = 0; i < p.m && i < 50; ++i) std::printf("%s%.17g", i ? ", " : "", g[i]);
      std::printf("], \"grad_norm\": %.17g, \"jac_sum\": %.17g, \"hess_sum\": %.17g}\n", std::sqrt(gn), js, hs);
    } catch (const NlError& e) {
      std::fprintf(stderr, "nlcheck: %s\n", e.what());
      status = 2;
    }
  }
  return status;
}
