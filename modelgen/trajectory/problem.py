"""Assemble a whole scenario into one modelgen Model, and map a solution back to trajectories.

The NLP (13): minimise ``Σ_a w_a·tf(a)`` over every vehicle's node states and controls, free
durations and avoidance duals, subject to the dynamics (7), path constraints (10), boundary
conditions (11)–(12), obstacle avoidance (16)–(18) and pairwise avoidance (22)–(23), (32)–(34).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

import modelgen as mg
from modelgen.trajectory import avoidance as av
from modelgen.trajectory import certify
from modelgen.trajectory.initial import initial_duals
from modelgen.trajectory.nodes import Grid, make_grid
from modelgen.trajectory.scenario import Discretisation, Scenario
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.transcription import Scaling, VehicleNLP, add_vehicles


@dataclass
class Problem:
    """The model and the index maps needed to read trajectories and duals back out of it.

    ``pairs`` holds the interval pairs ``(a, b, k, j)`` in the NLP, one row per dual of ``pair_y``.
    ``point_rows`` names the constraint families with one row per evaluation point (the vehicle of
    each row, its points in order), ``interval_rows`` the variables and families whose rows are
    one vehicle's evaluation intervals (obstacle avoidance), ``pair_rows`` those with one row per
    interval pair: what a round or a refinement reshapes. The vehicles in ``fixed`` fly a given
    trajectory: their variables are fixed (:func:`fix_vehicles`) and constrained by nothing but the
    pairs with the others.
    """

    scenario: Scenario
    model: Any
    grid: Grid
    scaling: Scaling
    T: Any
    vehicles: list[VehicleNLP]
    obstacles: list[av.Obstacle4D]
    zone: av.Zone | None
    obstacle_duals: dict[tuple[int, int], tuple[Any, Any]] = field(default_factory=dict)
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))
    pair_y: Any = None
    point_rows: dict[str, np.ndarray] = field(default_factory=dict)
    interval_rows: dict[str, int] = field(default_factory=dict)
    pair_rows: set[str] = field(default_factory=set)
    fixed: frozenset[int] = frozenset()

    @property
    def n_pair_intervals(self) -> int:
        """Interval pairs in the NLP, over all vehicle pairs."""
        return len(self.pairs)

    @property
    def zone_distance(self) -> float:
        """The separation distance in scaled units."""
        return self.scenario.separation.distance / self.scaling.length

    @property
    def eval_s(self) -> list[np.ndarray]:
        """Every vehicle's evaluation points in normalised time."""
        return [v.eval_s for v in self.vehicles]


def build(scenario: Scenario, disc: Discretisation | None = None, eval_s: list[np.ndarray] | None = None,
          pairs: np.ndarray | None = None, fixed: frozenset[int] = frozenset()) -> Problem:
    """Build the NLP of ``scenario`` (optionally with another discretisation).

    ``eval_s``: each vehicle's evaluation points (default: the discretisation's uniform ones);
    ``pairs``: the interval pairs to constrain (default: all of them that involve a vehicle not
    fixed, pruned if the scenario says so); ``fixed``: vehicles whose trajectory is given, with no
    dynamics, path or obstacle constraints of their own (fix them with :func:`fix_vehicles`).
    """
    disc = disc or scenario.discretisation
    grid = make_grid(disc.elements, disc.nodes, disc.eval_points, disc.family)
    scaling = Scaling(scenario.length, scenario.time)
    m = mg.Model(scenario.name)
    specs = scenario.vehicles
    eval_s = eval_s if eval_s is not None else [grid.eval_s] * len(specs)
    T = m.var("T", shape=len(specs), lb=[v.duration[0] / scaling.time for v in specs],
              ub=[v.duration[1] / scaling.time for v in specs])
    explicit = disc.eval_states == "explicit"
    vehicles, point_rows = add_vehicles(m, specs, grid, scaling, T, eval_s, explicit, fixed)
    obstacles = [av.scaled_obstacle(o, scaling) for o in scenario.obstacles]
    zone = av.scaled_zone(scenario.separation, scaling) if scenario.separation else None
    prob = Problem(scenario, m, grid, scaling, T, vehicles, obstacles, zone, point_rows=point_rows, fixed=fixed)
    for a, veh in enumerate(vehicles):
        for o, obs in enumerate(obstacles if a not in fixed else ()):
            before = len(m.constraints)
            prob.obstacle_duals[a, o] = y, aux = av.add_obstacle(m, veh, obs)
            declared = list(m.constraints)[before:] + [item.name for item in (y, aux) if item is not None]
            prob.interval_rows.update({name: a for name in declared})
    if zone is not None and len(vehicles) > 1:
        prob.pairs = all_pairs(prob) if pairs is None else np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
        if len(prob.pairs):
            before = len(m.constraints)
            prob.pair_y = av.add_pairs(m, av.EvalTable(m, vehicles, zone.axes, T), zone, prob.pairs)
            prob.pair_rows = {prob.pair_y.name, *list(m.constraints)[before:]}
    _objective(m, prob, scenario)
    return prob


def all_pairs(prob: Problem) -> np.ndarray:
    """Every interval pair of every vehicle pair with a free vehicle, less those that can never
    overlap in time when pruning."""
    return free_pairs(prob, av.interval_pairs(prob.eval_s, *windows(prob), prob.zone.prune))


def free_pairs(prob: Problem, pairs: np.ndarray) -> np.ndarray:
    """The rows of ``pairs`` with at least one vehicle that is not fixed: the others cannot change."""
    return pairs if not prob.fixed else pairs[free_rows(prob, pairs)]


def free_rows(prob: Problem, pairs: np.ndarray) -> np.ndarray:
    """Mask of the rows of ``pairs`` with at least one vehicle that is not fixed."""
    fixed = np.zeros(len(prob.vehicles), dtype=bool)
    fixed[list(prob.fixed)] = True
    return ~(fixed[pairs[:, 0]] & fixed[pairs[:, 1]])


def fix_vehicles(prob: Problem) -> None:
    """Fix the variables of the vehicles in ``prob.fixed`` at their start values (set them first
    with :func:`initialise` from the given trajectories)."""
    mask = np.zeros(len(prob.vehicles), dtype=bool)
    mask[list(prob.fixed)] = True
    for a in prob.fixed:
        veh = prob.vehicles[a]
        for var in (veh.X, veh.U, veh.R):
            if var is not None:
                var.fix()
    if mask.any():
        prob.T.fix(mask=mask)


def windows(prob: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start times and the bounds on the durations of the vehicles, scaled: ``(t0, T_min, T_max)``."""
    t0 = np.array([v.t0 for v in prob.vehicles])
    return t0, np.asarray(prob.T.lb, dtype=float), np.asarray(prob.T.ub, dtype=float)


def _objective(m: Any, prob: Problem, scenario: Scenario) -> None:
    """(5) with optional weights, plus the optional control-effort term (off by default)."""
    weights = np.array([v.weight for v in scenario.vehicles])
    t0 = np.array([v.t0 for v in prob.vehicles])
    cost = mg.sum(weights * (t0 + prob.T))
    if scenario.effort > 0:
        for veh in prob.vehicles:
            model = veh.spec.model
            if model.effort is None:
                density = mg.sum(veh.U * veh.U, axis=0)
            else:
                density = model.effort([veh.U[j] * veh.u_scale[j] for j in range(len(veh.u_scale))], veh.spec.params)
            cost = cost + scenario.effort / prob.grid.n_colloc * mg.sum(density)
    m.minimize(cost, name="total_time")


def initialise(prob: Problem, guesses: list[Trajectory], separating: bool = False,
               pair_rows: np.ndarray | None = None) -> None:
    """Start values of every variable from the guesses, duals included (never zero duals);
    ``separating``: pair duals as :func:`pair_duals_from` says; ``pair_rows``: the rows of
    ``pairs`` whose duals need start values (None: all; a warm start carries the others')."""
    L, Tr = prob.scaling.length, prob.scaling.time
    guesses = [replace(g, eval_s=v.eval_s) for v, g in zip(prob.vehicles, guesses)]
    for veh, g in zip(prob.vehicles, guesses):
        veh.X.init = np.clip(g.X / veh.x_scale[:, None], veh.X.lb, veh.X.ub)
        veh.U.init = np.clip(g.U / veh.u_scale[:, None], veh.U.lb, veh.U.ub)
    prob.T.init = np.clip([g.T / Tr for g in guesses], prob.T.lb, prob.T.ub)
    for (a, o), (y, aux) in prob.obstacle_duals.items():
        obs, g = prob.obstacles[o], guesses[a]
        k = np.arange(prob.vehicles[a].ne - 1)
        corners = np.array([np.column_stack(obs.relative(*_scaled_eval(g, obs.axes, k + off, L, Tr)))
                            for (off,) in av.OBSTACLE_CORNERS])
        y.init = initial_duals(obs.cset, corners)
        if aux is not None:
            aux.init = np.abs(y.init[:, -1:])
    for veh, g in zip(prob.vehicles, guesses):
        if veh.R is not None:
            veh.R.init = g.eval_states()[g.axis_rows(veh.position_names)] / L
    if prob.pair_y is not None and pair_rows is None:
        prob.pair_y.init = pair_duals_from(prob, guesses, separating)
    elif prob.pair_y is not None and len(pair_rows):
        start = prob.pair_y.init.copy()
        start[pair_rows] = pair_duals_from(prob, guesses, separating, pair_rows)
        prob.pair_y.init = start


def pair_duals_from(prob: Problem, trajs: list[Trajectory], separating: bool = False,
                    rows: np.ndarray | None = None) -> np.ndarray:
    """Start values of the pair duals from trajectories: a separating direction at the four corners
    of each row (of ``rows`` of ``pairs`` only, if given; each row's value is its own).

    The direction of the corners' mean relative vector (:func:`initial.initial_duals`), or with
    ``separating``, where it gives a larger smallest corner value, the best dual of the corners
    (:func:`certify.best_duals`, its time component under the same cap): a row the trajectories
    keep apart then starts on the feasible side of its four constraints, and a conflicting one
    as near to it as one dual gets. Avoidance in rounds takes these, since its rows enter the NLP
    because they come near; with every interval pair in one NLP (the paper's setting) the mean
    direction is kept, which Table I is measured from.
    """
    L, Tr = prob.scaling.length, prob.scaling.time
    pairs = prob.pairs if rows is None else prob.pairs[rows]
    trajs = [replace(tr, eval_s=v.eval_s) for v, tr in zip(prob.vehicles, trajs)]
    points = [_scaled_eval(tr, prob.zone.axes, np.arange(v.ne), L, Tr) for v, tr in zip(prob.vehicles, trajs)]
    offsets = np.concatenate([[0], np.cumsum([v.ne for v in prob.vehicles])])
    positions = np.concatenate([np.array(p) for p, _ in points], axis=1)
    times = np.concatenate([t for _, t in points])
    corners = []
    for oa, ob in av.PAIR_CORNERS:
        ra, rb = offsets[pairs[:, 0]] + pairs[:, 2] + oa, offsets[pairs[:, 1]] + pairs[:, 3] + ob
        corners.append(np.column_stack(av.pair_relative(list(positions[:, ra]), times[ra], list(positions[:, rb]), times[rb])))
    cap = min(_time_cap(prob), prob.zone.dual_time_bound)
    start = initial_duals(prob.zone.cset, np.array(corners), time_cap=cap)
    if not separating:
        return start
    positions_per_vehicle, times_per_vehicle = [np.array(p) for p, _ in points], [t for _, t in points]
    best, value = certify.best_duals(pairs, positions_per_vehicle, times_per_vehicle, prob.scenario.separation.shape,
                                     prob.zone_distance, cap)
    better = value > certify.corner_minimum(pairs, positions_per_vehicle, times_per_vehicle, start)
    return np.where(better[:, None], best, start)


def _time_cap(prob: Problem) -> float:
    """Largest start value of a pair dual's time component: that of its spatial part, ``1/d``.

    A larger time component adds nothing the initial point needs, and it starts Ipopt far out
    along a direction in which the Lagrangian has no curvature: with a cap of 50, Table I case 3
    took five times the iterations to the same optimum.
    """
    return prob.scaling.length / prob.scenario.separation.distance


def _scaled_eval(g: Trajectory, axes: tuple[str, ...], idx: np.ndarray, L: float, Tr: float) -> tuple[list[np.ndarray], np.ndarray]:
    pts = g.eval_states()[g.axis_rows(axes)][:, idx] / L
    return list(pts), g.eval_times[idx] / Tr


def trajectories(prob: Problem, value: Callable[[Any], np.ndarray]) -> list[Trajectory]:
    """Trajectories in user units from ``value(var) -> array`` (e.g. ``Result.value``)."""
    T = np.asarray(value(prob.T), float) * prob.scaling.time
    return [Trajectory(v.name, v.spec.model, v.spec.params, prob.grid, v.spec.start_time, float(T[a]),
                       np.asarray(value(v.X)) * v.x_scale[:, None], np.asarray(value(v.U)) * v.u_scale[:, None],
                       v.eval_s) for a, v in enumerate(prob.vehicles)]


def with_discretisation(scenario: Scenario, elements: int | None = None, nodes: int | None = None,
                        eval_points: int | None = None, family: str | None = None) -> Scenario:
    """A copy of ``scenario`` with some discretisation settings overridden (None keeps them)."""
    d = scenario.discretisation
    new = replace(d, elements=elements or d.elements, nodes=nodes or d.nodes, eval_points=eval_points or d.eval_points,
                  family=family or d.family)
    return replace(scenario, discretisation=new)
