"""What a scenario's solve came to: :class:`ScenarioResult`, and its ``results.json``."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.result import Result
from modelgen.trajectory.scenario import Scenario
from modelgen.trajectory.solution import Trajectory


@dataclass
class ScenarioResult:
    """What a scenario came to: status, objective, times per stage, trajectories, checks and files."""

    scenario: Scenario
    status: str
    solve_result_num: int | None
    message: str
    objective_scaled: float | None
    iterations: int | None
    solver_time_s: float | None
    times: dict[str, float]
    trajectories: list[Trajectory]
    checks: dict[str, Any] | None
    files: dict[str, str]
    n_vars: int
    n_cons: int
    n_pair_intervals: int
    solver: str | None
    solver_options: dict[str, Any]
    wall_time_s: float
    limit: dict[str, Any] | None = None
    result: Result | None = None
    avoidance: str = "all"
    rounds: list[dict[str, Any]] = field(default_factory=list)
    refinement_passes: int = 0
    refinement_note: str | None = None
    pairs_certified: int | None = None
    pairs_uncertified: int | None = None
    kkt_time_s: float | None = None
    initial_durations: dict[str, float] = field(default_factory=dict)
    initial_note: str | None = None
    planner: str = "coupled"

    @property
    def objective(self) -> float | None:
        """The objective in the scenario's time unit (seconds)."""
        return None if self.objective_scaled is None else self.objective_scaled * self.scenario.time

    @property
    def pipeline_time_s(self) -> float:
        """Build + write + solve + read: the time from scenario to mapped solution."""
        return sum(self.times.get(k, 0.0) for k in ("build", "write", "solve", "read"))

    @property
    def finishing_times(self) -> dict[str, float]:
        return {tr.name: tr.tf for tr in self.trajectories}

    @property
    def has_point(self) -> bool:
        """True when the solver returned a point that was mapped back."""
        return bool(self.trajectories)

    def to_json(self) -> dict[str, Any]:
        """The content of ``results.json`` (times in seconds, the objective in the scenario's time unit)."""
        found = self.checks or {"separation": None, "incursion": None, "reintegration": None}
        sep, inc, rei = found["separation"], found["incursion"], found["reintegration"]
        sc, d = self.scenario, self.scenario.discretisation
        return _jsonable({
            "scenario": sc.name,
            "source": sc.source,
            "status": self.status,
            "solve_result_num": self.solve_result_num,
            "message": self.message,
            "objective": self.objective,
            "objective_scaled": self.objective_scaled,
            "iterations": self.iterations,
            "solver_time_s": self.solver_time_s,
            "kkt_time_s": self.kkt_time_s,
            "pipeline_time_s": self.pipeline_time_s,
            "wall_time_s": self.wall_time_s,
            "times": self.times,
            "limit": self.limit,
            "has_point": self.has_point,
            "finishing_times": self.finishing_times,
            "durations": {tr.name: tr.T for tr in self.trajectories},
            "initial_durations": self.initial_durations,
            "initial_note": self.initial_note,
            "min_separation_ratio": None if sep is None else sep["min_ratio"],
            "min_separation_ratio_poly": None if sep is None else sep["min_ratio_poly"],
            "separation": sep,
            "max_obstacle_incursion": None if inc is None else inc["max_incursion"],
            "max_obstacle_incursion_poly": None if inc is None else inc["max_incursion_poly"],
            "obstacles": None if inc is None else inc["obstacles"],
            "reintegration_error": None if rei is None else rei["max_relative_error"],
            "reintegration": None if rei is None else rei["vehicles"],
            "trajectories": {tr.name: _trajectory_json(tr) for tr in self.trajectories},
            "n_vars": self.n_vars,
            "n_cons": self.n_cons,
            "n_pair_intervals": self.n_pair_intervals,
            "avoidance": self.avoidance,
            "planner": self.planner,
            "rounds": self.rounds,
            "refinement_passes": self.refinement_passes,
            "refinement_note": self.refinement_note,
            "pairs_in_nlp": self.n_pair_intervals,
            "pairs_certified": self.pairs_certified,
            "pairs_uncertified": self.pairs_uncertified,
            "discretisation": {"elements": d.elements, "nodes": d.nodes, "eval_points": d.eval_points,
                               "family": d.family, "eval_states": d.eval_states},
            "initial": sc.initial,
            "solver": self.solver,
            "solver_options": self.solver_options,
            "files": self.files,
        })


def write_json(path: Path, content: dict[str, Any]) -> None:
    """Write ``results.json`` under a temporary name, then rename: never half a file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(content, indent=2) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _trajectory_json(tr: Trajectory) -> dict[str, Any]:
    """States at the evaluation points and nodes, in user units, for plotting or checking elsewhere."""
    names = tr.model.state_names
    return {
        "t0": tr.t0, "tf": tr.tf,
        "eval_times": tr.eval_times.tolist(),
        "eval_states": dict(zip(names, tr.eval_states().tolist())),
        "node_times": tr.node_times.tolist(),
        "node_states": dict(zip(names, tr.X.tolist())),
    }


def _jsonable(value: Any) -> Any:
    """Non-finite floats become None (JSON has no inf/nan); numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
