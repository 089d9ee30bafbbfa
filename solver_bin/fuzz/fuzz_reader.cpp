// fuzz_reader.cpp - libFuzzer target for the .nl reader and the evaluator.
// Every input must either be rejected with NlError or read and evaluated without a crash,
// a sanitizer report or a hang.  Build and run: bash solver_bin/fuzz/run.sh [seconds]
#include <cstddef>
#include <cstdint>
#include <vector>

#include "expr.hpp"
#include "nl_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace nlsolve;
  try {
    Problem p = read_nl_buffer("fuzz-input", reinterpret_cast<const char*>(data), size);
    if (p.n > 2000 || p.pool.nodes.size() > 200000) return 0;   // keep one run short
    Evaluator ev(p, p.nobj > 0 ? 0 : -1);
    if (ev.hess_row().size() > 1000000) return 0;
    ev.set_x(p.x0.data());
    std::vector<double> g(p.m), grad(p.n), jac(ev.jac_row().size()), hess(ev.hess_row().size());
    std::vector<double> lam(p.m, 1.0);
    (void)ev.obj_value();
    ev.con_values(g.data());
    ev.obj_grad(grad.data());
    ev.jac_values(jac.data());
    ev.hess_values(1.0, lam.data(), hess.data());
  } catch (const NlError&) {
  }
  return 0;
}
