// nlcheck.cpp - reads an .nl file and evaluates everything once at its starting point, without
// Ipopt.  Used by the sanitizer test (built with ASan/UBSan) and for quick checks:
//   nlcheck file.nl   -> one JSON line {"n","m","f","g","grad_norm","jac_sum","hess_sum"}, exit 0
//                        or one error line on stderr, exit 2
#include <cmath>
#include <cstdio>
#include <vector>

#include "expr.hpp"
#include "nl_reader.hpp"

using namespace nlsolve;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: nlcheck file.nl\n");
    return 1;
  }
  int status = 0;
  for (int a = 1; a < argc; ++a) {
    try {
      Problem p = read_nl_file(argv[a]);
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
