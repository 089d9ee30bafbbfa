"""Warm rounds of the bundled driver: ldlt's order lets Ipopt factorize about once per trial.

With METIS's orders in every warm round, each trial without a Hessian regularization came out
singular (2.4 factorizations per iteration in the second round of the ring of 20); with AMD's
alone, the ring of 20's second round paired every constraint row of its first matrix for good
(816,194 entries in L where METIS's order has 82,237, and 8 s where the whole case takes 1 s).
The bundled profile's ``auto`` keeps whichever fills L less.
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
