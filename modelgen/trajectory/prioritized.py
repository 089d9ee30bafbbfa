"""Prioritized planning: each vehicle in turn avoids those before it, which fly their planned trajectories.

The baseline that users compare a coupled planner with. Vehicle ``k`` is one NLP (solved in rounds,
as the coupled planner solves its NLP) in which the earlier vehicles that can come near it are fixed
at their planned trajectories (:func:`modelgen.trajectory.problem.fix_vehicles`): they add pair
constraints with ``k`` and nothing else. "Can come near" is judged on space–time boxes around the
evaluation points, grown by ``margin`` separations: a vehicle whose box stays apart from ``k``'s is
left out, and if ``k``'s solution then reaches into its box, ``k`` is solved again with it. The
objective is the sum of the vehicles' finishing times, each as good as the vehicles before it allow.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from modelgen.errors import ModelgenError
from modelgen.trajectory import rounds
from modelgen.trajectory.round_loop import Answer, RoundLog, RoundPlan, SolverSetup, WriteSettings, run_rounds, settle
from modelgen.trajectory.scenario import Scenario
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.stage_clock import StageClock

NEAR_MARGIN = 2.0   # separations between the boxes of two vehicles that are planned together


@dataclass(frozen=True)
class VehiclePlan:
    """One vehicle's turn: the earlier vehicles it avoids and the rounds that planned it."""

    vehicle: str
    avoided: tuple[str, ...]
    log: RoundLog
    answer: Answer

    @property
    def solved(self) -> bool:
        return self.answer.round.solved and bool(self.answer.round.trajectories)

    def trajectory(self) -> Trajectory:
        """The vehicle's own trajectory: the last of its NLP's vehicles."""
        return self.answer.round.trajectories[-1]


def plan_in_turn(clock: StageClock, sc: Scenario, plan: RoundPlan, guesses: list[Trajectory], solver: SolverSetup,
                 files: WriteSettings, done: list[VehiclePlan]) -> list[Trajectory] | None:
    """Plan the vehicles one after the other; each turn lands in ``done``. The trajectories of all
    vehicles in order, or None once a vehicle's NLP ends without a solution."""
    if sc.effort > 0:
        raise ModelgenError(f"scenario {sc.name}: prioritized planning supports the minimum-time objective only "
                            "(the scenario's [objective] effort is not 0)")
    planned: list[Trajectory] = []
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    folder = files.folder / "prioritized"
    folder.mkdir(parents=True, exist_ok=True)
    for k, guess in enumerate(guesses):
        turn = _plan_vehicle(clock, sc, plan, k, guess, planned, boxes, solver, replace(files, folder=folder))
        done.append(turn)
        if not turn.solved:
            return None
        planned.append(turn.trajectory())
        boxes.append(_box(planned[-1]))
    return planned


def _plan_vehicle(clock: StageClock, sc: Scenario, plan: RoundPlan, k: int, guess: Trajectory,
                  planned: list[Trajectory], boxes: list[tuple[np.ndarray, np.ndarray]], solver: SolverSetup,
                  files: WriteSettings) -> VehiclePlan:
    """Vehicle ``k`` against the planned vehicles near it (``boxes``: their space–time boxes),
    again with more of them until its solution stays clear of the boxes of those left out."""
    distance = NEAR_MARGIN * sc.separation.distance if sc.separation else 0.0
    near = _near(guess, boxes, distance) if sc.separation else []
    while True:
        turn = _solve_vehicle(clock, sc, plan, k, guess, planned, near, solver, files)
        if not turn.solved or not sc.separation:
            return turn
        reached = sorted(set(_near(turn.trajectory(), boxes, distance)) - set(near))
        if not reached:
            return turn
        near = sorted(set(near) | set(reached))


def _solve_vehicle(clock: StageClock, sc: Scenario, plan: RoundPlan, k: int, guess: Trajectory,
                   planned: list[Trajectory], near: list[int], solver: SolverSetup,
                   files: WriteSettings) -> VehiclePlan:
    """One NLP: the vehicles ``near`` fixed at their plans, then vehicle ``k`` free; in rounds when it avoids any."""
    vehicles = tuple(sc.vehicles[j] for j in near) + (sc.vehicles[k],)
    name = sc.vehicles[k].name
    sub = replace(sc, name=f"{sc.name}-{name}", vehicles=vehicles)
    fixed = frozenset(range(len(near)))
    sub_plan = replace(plan, in_rounds=bool(near), fixed=fixed)
    log = RoundLog()
    sub_files = replace(files, name=sub.name)
    run_rounds(clock, sub, sub_plan, [planned[j] for j in near] + [guess], solver, sub_files, log)
    return VehiclePlan(name, tuple(sc.vehicles[j].name for j in near), log, settle(clock, log, sub_files))


def _near(trajectory: Trajectory, boxes: list[tuple[np.ndarray, np.ndarray]], distance: float) -> list[int]:
    """The planned vehicles whose space–time boxes come within ``distance`` of ``trajectory``'s in
    space and overlap it in time."""
    if not boxes:
        return []
    low, high = _box(trajectory)
    lows, highs = np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes])
    gap = np.maximum(lows - high, low - highs)
    return np.flatnonzero((gap[:, :-1] <= distance).all(axis=1) & (gap[:, -1] <= 0.0)).tolist()


def _box(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest position along each axis at the evaluation points and nodes, then the time window."""
    axes = tuple(trajectory.model.position)
    rows = trajectory.axis_rows(axes)
    points = np.concatenate([trajectory.eval_states()[rows], trajectory.X[rows]], axis=1)
    return (np.append(points.min(axis=1), trajectory.t0), np.append(points.max(axis=1), trajectory.tf))


def objective_scaled(sc: Scenario, trajectories: list[Trajectory]) -> float:
    """The scenario's minimum-time objective at the planned trajectories, in its scaled time unit."""
    weights = np.array([v.weight for v in sc.vehicles])
    return float(np.sum(weights * np.array([tr.tf for tr in trajectories])) / sc.time)


def certification(done: list[VehiclePlan]) -> rounds.Certification | None:
    """The turns' certifications of the pairs left out of their NLPs, added up (None without any)."""
    found = [t.answer.round.verdict.certification for t in done
             if t.answer.round.verdict is not None and t.answer.round.verdict.certification is not None]
    if not found:
        return None
    return rounds.Certification(sum(c.in_nlp for c in found), sum(c.proved for c in found),
                                sum(c.certified for c in found), np.concatenate([c.uncertified for c in found]))


def records(done: list[VehiclePlan]) -> list[dict[str, Any]]:
    """Every round of every vehicle's turn, each with the vehicle it planned and those it avoided."""
    return [{"vehicle": turn.vehicle, "avoided": len(turn.avoided), **r.record()}
            for turn in done for r in turn.log.rounds]
