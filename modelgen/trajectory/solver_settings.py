"""The solver options trajectory NLPs get by default, per solver profile.

A :class:`~modelgen.runner.SolverProfile` says what a solver can do (warm start, its own wall-time
limit, bound suffixes); what a trajectory NLP needs from it lives here. The options of a solve
are, from weakest to strongest: ``options``, then ``rounds`` when avoidance is solved in rounds,
then ``warm`` for an NLP that starts from the previous one's primal-dual point, then the scenario's
``[solver] options``, then the user's. ``retry`` is laid over the options of an attempt that ended
without a solution, for one more attempt.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from modelgen.runner import SolverProfile


@dataclass(frozen=True)
class TrajectorySettings:
    """Default options for the trajectory NLPs of one solver profile (see the module's docstring)."""

    options: Mapping[str, str] = field(default_factory=dict)
    rounds: Mapping[str, str] = field(default_factory=dict)
    warm: Mapping[str, str] = field(default_factory=dict)
    retry: Mapping[str, str] = field(default_factory=dict)

    def for_solve(self, in_rounds: bool, warm: bool, given: Mapping[str, object]) -> dict[str, object]:
        """The options of one NLP: avoidance in rounds or not, started from a previous NLP's
        primal-dual point or from the initial guess; ``given`` (the scenario's and the user's) win."""
        return {**self.options, **(self.rounds if in_rounds else {}), **(self.warm if warm else {}), **given}


# The adaptive barrier update converges on large encounters with explicit evaluation states where
# the monotone one stalls. The later rounds end in a long tail at the barrier floor, so a round
# stops at the first iterate with a scaled error of 1e-5 and violations of 1e-6 (or at Ipopt's
# acceptable level held for 10 iterations): the separation is certified on the result anyway, not
# taken from the solver.
_ROUNDS = {"mu_strategy": "adaptive", "tol": "1e-5", "constr_viol_tol": "1e-6", "compl_inf_tol": "1e-6",
           "acceptable_tol": "1e-4", "acceptable_iter": "10", "acceptable_constr_viol_tol": "1e-6",
           "acceptable_compl_inf_tol": "1e-6"}
# A warm round's point is not optimal for its new rows, so slacks and bounds are pushed and relaxed
# as in a cold start, while the small multiplier pushes keep the previous duals where they were;
# mu_init serves the monotone retry (the adaptive update chooses its own). The point is nearly
# complementary, so the adaptive update takes a μ near its floor from the first iteration on; with
# Ipopt's floor of 1e-11 the fraction-to-the-boundary rule cuts the steps that make the new rows
# feasible to 10-50% of Newton's, so the floor is 1e-8. Its ceiling is 1e-3: once the steps that
# make the new rows feasible move the point off complementarity, the update raises μ to 1e-2..1e-1,
# and the round spends tens of iterations bringing it back down.
_WARM = {"mu_init": "1e-4", "mu_min": "1e-8", "mu_max": "1e-3", "warm_start_bound_push": "1e-6",
         "warm_start_mult_bound_push": "1e-6", "bound_push": "1e-2", "bound_frac": "1e-2",
         "bound_relax_factor": "1e-8"}

SETTINGS: dict[str, TrajectorySettings] = {
    # The bundled driver: its own sparse LDL^T (solver_bin/README.md) on two threads, ordered by AMD
    # when cold and, warm, by its automatic choice (below 20,000 rows whichever of AMD and METIS
    # fills L less, AMD from there on; solver_bin/README.md says why). A failed attempt is retried
    # with the monotone barrier update and METIS (with its maximum matching), which pairs every
    # zero-diagonal row where AMD's re-orders run out.
    "bundled": TrajectorySettings({"linear_solver": "ldlt", "ldlt_threads": "2"}, _ROUNDS,
                                  {**_WARM, "ldlt_ordering": "auto"},
                                  {"mu_strategy": "monotone", "ldlt_ordering": "metis"}),
    # Ipopt's own AMPL driver: the same, with its own linear solver.
    "ipopt": TrajectorySettings({}, _ROUNDS, _WARM, {"mu_strategy": "monotone"}),
}


def settings_for(profile: SolverProfile) -> TrajectorySettings:
    """The trajectory defaults of ``profile``; none for a solver this package knows nothing of."""
    return SETTINGS.get(profile.name, TrajectorySettings())
