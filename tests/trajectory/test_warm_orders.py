"""Warm rounds of the bundled driver: ldlt's order lets Ipopt factorize about once per trial.

An order that leaves the zero pivots of the trials without a Hessian regularization doubles the
factorizations per iteration (METIS's on every warm round), and one that pairs every constraint
row of a warm start's first matrix for good fills L many times over (AMD's below 20,000 rows);
the bundled profile's ``auto`` avoids both on the ring of 20.
"""
from modelgen.scenarios import generators
from modelgen.trajectory import SolveOptions, solve_scenario


def test_the_warm_rounds_of_a_ring_factorize_less_than_twice_per_iteration_with_a_small_factor():
    outcome = solve_scenario(generators.build("ring", n=20, initial="potential"), SolveOptions(comments=False))
    assert outcome.status == "solved"
    warm = [r for r in outcome.to_json()["rounds"] if r["round"] > 1]
    assert warm, "the ring of 20 is solved in more than one round"
    for r in warm:
        stats = r["solver_stats"][-1]
        assert stats["ldlt_factorizations"] / r["iterations"] < 2.0, r
        assert stats["ldlt_factor_entries"] < 300_000, r
