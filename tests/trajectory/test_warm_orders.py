"""Warm rounds of the bundled driver: ldlt's order lets Ipopt factorize about once per trial.

An order that leaves the zero pivots of the trials without a Hessian regularization doubles the
factorizations per iteration (METIS's on every warm round), and one that pairs every constraint
row of a warm start's first matrix for good fills L many times over (AMD's below 20,000 rows);
the bundled profile's ``auto`` avoids both on the ring of 24. The factorizations are counted over
all warm rounds: a round of a few iterations spends most of its own on its first matrices, which
are singular by construction (the new rows' multipliers are zero).
"""
from modelgen.scenarios import generators
from modelgen.trajectory import SolveOptions, solve_scenario


def test_the_warm_rounds_of_a_ring_factorize_less_than_twice_per_iteration_with_a_small_factor():
    outcome = solve_scenario(generators.build("ring", n=24, initial="potential"), SolveOptions(comments=False))
    assert outcome.status == "solved"
    warm = [r for r in outcome.to_json()["rounds"] if r["round"] > 1]
    assert warm, "the ring of 24 is solved in more than one round"
    factorizations = sum(r["solver_stats"][-1]["ldlt_factorizations"] for r in warm)
    assert factorizations / sum(r["iterations"] for r in warm) < 2.0, [(r["iterations"], r["solver_stats"]) for r in warm]
    for r in warm:
        assert r["solver_stats"][-1]["ldlt_factor_entries"] < 300_000, r


def test_the_warm_rounds_of_crossing_traffic_cost_what_they_add():
    """Each warm round of crossing traffic of 30 (35-41 new interval pairs on 59-137, the new rows'
    duals at their best separating dual) takes at most 20 iterations; with the barrier parameter
    allowed down to Ipopt's default 1e-11 the last takes more, its steps cut short at the boundary."""
    outcome = solve_scenario(generators.build("crossing", n=30, seed=0), SolveOptions(comments=False))
    assert outcome.status == "solved"
    warm = [r for r in outcome.to_json()["rounds"] if r["round"] > 1]
    assert len(warm) >= 2
    assert all(r["iterations"] <= 20 for r in warm), [r["iterations"] for r in warm]
