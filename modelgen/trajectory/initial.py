"""Initial guesses: straight lines, potential fields, and duals taken from the initial trajectory.

A guess is a :class:`Trajectory` in user units; states and controls at the nodes come from the
vehicle model's ``from_path`` (it turns a sampled position history into states and controls).
Duals are not started at zero (that violates every ``yᵀz ≥ 1``): each starts on the boundary of
its polar set, pointing along the initial relative position.
"""
from __future__ import annotations

import numpy as np

from modelgen.trajectory.nodes import Grid
from modelgen.trajectory.polar import SpaceTimeSet
from modelgen.trajectory.scenario import ObstacleSpec, Scenario, VehicleSpec
from modelgen.trajectory.solution import Trajectory


def _endpoints(spec: VehicleSpec) -> tuple[np.ndarray, np.ndarray]:
    pos = spec.model.position
    return (np.array([spec.start[p] for p in pos]), np.array([spec.goal[p] for p in pos]))


def _duration_guess(spec: VehicleSpec, length: float) -> float:
    lo, hi = spec.duration
    return float(np.clip(length / spec.model.speed(spec.params), lo, hi))


def from_positions(spec: VehicleSpec, grid: Grid, T: float, s: np.ndarray, r: np.ndarray) -> Trajectory:
    """A guess from positions ``r`` (dims × len(s)) sampled at normalised times ``s``."""
    t_nodes = grid.node_s * T
    r_nodes = np.array([np.interp(grid.node_s, s, ri) for ri in r])
    X, U_nodes = spec.model.from_path(t_nodes, r_nodes, spec.params)
    X = X.copy()
    names = spec.model.state_names
    for column, given in ((0, spec.start), (-1, spec.goal)):
        for name, value in given.items():
            X[names.index(name), column] = value
    U = U_nodes[:, grid.colloc_nodes]
    return Trajectory(spec.name, spec.model, spec.params, grid, spec.start_time, T, X, U)


def straight_line(spec: VehicleSpec, grid: Grid) -> Trajectory:
    """Constant-speed straight line from start to goal, duration from distance and nominal speed."""
    a, b = _endpoints(spec)
    T = _duration_guess(spec, float(np.linalg.norm(b - a)))
    s = np.array([0.0, 1.0])
    return from_positions(spec, grid, T, s, np.column_stack([a, b]))


def potential_field(scenario: Scenario, grid: Grid, steps_per_unit: int = 40,
                    influence: float = 3.0, gain: float = 1.0) -> list[Trajectory]:
    """Khatib-style potential fields for all vehicles at once, integrated in time (explicit Euler).

    Each vehicle moves at its nominal speed down an attractive potential to its goal plus repulsive
    potentials of the other vehicles (within ``influence`` separation distances) and of every
    obstacle active at that time; each history is then resampled onto the nodes.
    """
    specs = scenario.vehicles
    starts, goals = zip(*(_endpoints(v) for v in specs))
    speeds = np.array([v.model.speed(v.params) for v in specs])
    straight = np.array([np.linalg.norm(g - s) for s, g in zip(starts, goals)])
    dt = float(np.min(straight / speeds)) / steps_per_unit
    horizon = max(v.start_time + v.duration[1] for v in specs)
    field = _Field(scenario, influence, gain)
    r = [s.astype(float).copy() for s in starts]
    history: list[list[tuple[float, np.ndarray]]] = [[(v.start_time, s.copy())] for v, s in zip(specs, starts)]
    arrived: list[float | None] = [None] * len(specs)
    t = 0.0
    while any(a is None for a in arrived) and t < horizon:
        t += dt
        active = [arrived[j] is None and t >= specs[j].start_time for j in range(len(specs))]
        moves = [field.step(i, r, goals[i], active, t, speeds[i] * dt) if active[i] else np.zeros_like(r[i])
                 for i in range(len(specs))]
        for i, move in enumerate(moves):
            if not active[i]:
                continue
            r[i] = r[i] + move
            history[i].append((t, r[i].copy()))
            if np.allclose(r[i], goals[i]):
                arrived[i] = t
    return [_resample(v, grid, history[i], goals[i], speeds[i]) for i, v in enumerate(specs)]


class _Field:
    """The potential of one scenario: attraction to a goal, repulsion from vehicles and obstacles."""

    def __init__(self, scenario: Scenario, influence: float, gain: float):
        self.scenario = scenario
        self.sep = scenario.separation.distance if scenario.separation else 0.0
        self.influence, self.gain = influence, gain

    def step(self, i: int, r: list[np.ndarray], goal: np.ndarray, active: list[bool], t: float,
             length: float) -> np.ndarray:
        """Vehicle ``i``'s move of ``length`` along the negative gradient (straight to the goal when close)."""
        to_goal = goal - r[i]
        dist = float(np.linalg.norm(to_goal))
        if dist <= length:
            return to_goal
        push = to_goal / dist
        if self.sep > 0:
            for j, other in enumerate(r):
                if j != i and active[j]:
                    push = push + self.gain * _repulsion(r[i] - other, self.sep, self.influence)
        positions = self.scenario.vehicles[i].model.position
        for obs in self.scenario.obstacles:
            push = push + self.gain * _obstacle_repulsion(obs, r[i], positions, t, self.influence, self.sep)
        return length * push / max(float(np.linalg.norm(push)), 1e-12)


def _resample(spec: VehicleSpec, grid: Grid, history: list[tuple[float, np.ndarray]], goal: np.ndarray,
              speed: float) -> Trajectory:
    """A guess from a simulated history (completed by a straight leg if the goal was not reached)."""
    times = np.array([h[0] for h in history])
    pts = np.array([h[1] for h in history]).T
    if not np.allclose(pts[:, -1], goal):
        times = np.append(times, times[-1] + np.linalg.norm(goal - pts[:, -1]) / speed)
        pts = np.column_stack([pts, goal])
    T = float(np.clip(times[-1] - spec.start_time, *spec.duration))
    s = (times - times[0]) / max(times[-1] - times[0], 1e-12)
    return from_positions(spec, grid, T, s, pts)


def _repulsion(d: np.ndarray, sep: float, influence: float) -> np.ndarray:
    """Gradient-descent direction of ``(1/ρ − 1/ρ0)²`` for distance ``ρ`` in units of ``sep``."""
    rho = float(np.linalg.norm(d)) / sep
    if rho >= influence or rho == 0.0:
        return np.zeros_like(d)
    return (1.0 / rho - 1.0 / influence) / rho**2 * d / (rho * sep)


def _obstacle_repulsion(obs: ObstacleSpec, r: np.ndarray, positions: tuple[str, ...], t: float,
                        influence: float, sep: float) -> np.ndarray:
    """Repulsion from the nearest point of an obstacle that exists at time ``t`` (bounding-box proxy)."""
    if obs.time is not None and not (obs.time[0] <= t <= obs.time[1]):
        return np.zeros_like(r)
    idx = [positions.index(a) for a in obs.axes]
    centre = obs.center + obs.velocity * t
    half = obs.size if obs.shape == "box" else (
        np.full(len(obs.axes), obs.size[0]) if obs.shape in ("disk", "ball")
        else np.max(np.abs(obs.size - obs.center), axis=0))
    rel = r[idx] - centre
    nearest = np.clip(rel, -half, half)
    out = np.zeros_like(r)
    scale = max(sep, 0.1 * float(np.min(half)))
    out[idx] = _repulsion(rel - nearest if np.any(rel != nearest) else rel, scale, influence)
    return out


def initial_duals(cset: SpaceTimeSet, corners: np.ndarray, time_cap: float = 1.0) -> np.ndarray:
    """Duals (M × d) for relative vectors ``corners`` (n_corners × M × d), on the boundary of ``C°``.

    Starts from the best dual of the mean relative vector; with a free time component (vehicle
    pairs) that component is then chosen on a grid over ``[-time_cap, time_cap]`` to maximise
    the worst corner's ``yᵀz``.
    """
    mean = corners.mean(axis=0)
    y = cset.best_dual(mean)
    if cset.time_mode == "free":
        cap = time_cap
        grid = np.linspace(-cap, cap, 401)
        spatial = np.einsum("cmd,md->cm", corners[..., :-1], y[:, :-1])
        worst = np.min(spatial[:, :, None] + corners[..., -1][:, :, None] * grid[None, None, :], axis=0)
        y[:, -1] = grid[np.argmax(worst, axis=1)]
    return y
