"""The paper's method on top of the modelling layer: collocation, 4-D obstacles, multi-vehicle avoidance.

Data flow: scenario file -> :mod:`problem` (one Model per round) -> solve -> :mod:`solution`
trajectories -> :mod:`checks` (dense-grid separation, obstacle incursion, re-integration), all
driven by :func:`solve_scenario` in :mod:`pipeline`; figures are the caller's (``modelgen.report``).
See README.md in this folder.
"""
from modelgen.trajectory.pipeline import STAGES, ScenarioResult, SolveOptions, solve_scenario

__all__ = ["STAGES", "ScenarioResult", "SolveOptions", "solve_scenario"]
