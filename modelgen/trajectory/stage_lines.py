"""The one-line progress texts of a scenario's stages; ``results.json`` keeps every value in full."""
from __future__ import annotations

from typing import Any

import numpy as np

from modelgen.result import Result
from modelgen.trajectory import problem, rounds
from modelgen.trajectory.scenario import Scenario
from modelgen.trajectory.solution import Trajectory

LISTED_VEHICLES = 6  # lines name every vehicle's value up to this many vehicles


def load_line(sc: Scenario) -> str:
    d = sc.discretisation
    return (f"{sc.name}: {len(sc.vehicles)} vehicle(s), {len(sc.obstacles)} obstacle(s); {d.elements} element(s) "
            f"x {d.nodes} {d.family.upper()} nodes, {d.eval_points} evaluation points")


def build_line(prob: problem.Problem) -> str:
    m = prob.model
    return f"{m.n_vars} variables, {m.n_cons} constraints, {prob.n_pair_intervals} interval pairs"


def initial_line(sc: Scenario, guesses: list[Trajectory]) -> str:
    return f"{sc.initial} guess, duals from it; durations " + _per_vehicle({g.name: g.T for g in guesses}, 2,
                                                                           "shortest", "longest")


def solve_line(result: Result) -> str:
    first = result.message.splitlines()[0] if result.message else ""
    return f"{result.status.word}: {first}; {result.iterations} iterations, solver time {result.solver_time_s} s"


def certify_line(certification: rounds.Certification, added: np.ndarray | None = None) -> str:
    """The certification of the interval pairs left out of an NLP, and how many join the next round."""
    text = (f"{certification.in_nlp} interval pairs in the NLP; of those outside it, {certification.proved} "
            f"cannot meet in time, {certification.certified} certified, {certification.n_uncertified} "
            f"without a certificate")
    return text if added is None else f"{text}; {len(added)} to add"


def refine_line(prob: problem.Problem, refined: tuple[list[np.ndarray], np.ndarray] | None) -> str:
    """Whether the polynomials come too close, and the evaluation points refinement adds."""
    if refined is None:
        return "the polynomials are clear: no evaluation points added"
    before, after = sum(len(s) for s in prob.eval_s), sum(len(s) for s in refined[0])
    return f"the polynomials come too close: {after - before} evaluation points added ({after} in all)"


def read_line(trajs: list[Trajectory]) -> str:
    if not trajs:
        return "the solver returned no point"
    return "finishing times " + _per_vehicle({tr.name: tr.tf for tr in trajs}, 3, "first", "last")


def _per_vehicle(values: dict[str, float], digits: int, low: str, high: str) -> str:
    """Every vehicle's value up to ``LISTED_VEHICLES`` vehicles, else the range and the vehicles at its
    ends, so that a progress line stays short at any size (``results.json`` keeps every value)."""
    if len(values) <= LISTED_VEHICLES:
        return ", ".join(f"{name} = {value:.{digits}f} s" for name, value in values.items())
    first, last = min(values, key=values.get), max(values, key=values.get)
    return (f"{values[first]:.{digits}f} to {values[last]:.{digits}f} s over {len(values)} vehicles "
            f"({low} {first}, {high} {last})")


def checks_line(found: dict[str, Any]) -> str:
    sep, inc, rei = found["separation"], found["incursion"], found["reintegration"]
    text = f"separation ratio {sep['min_ratio']:.4f} (straight), {sep['min_ratio_poly']:.4f} (polynomial); " if sep else ""
    return (text + f"obstacle incursion {inc['max_incursion']:.2e} (straight), {inc['max_incursion_poly']:.2e} "
            f"(polynomial); re-integration error {rei['max_relative_error']:.2e}")
