"""Avoidance constraints: 4-D obstacles (16)–(18) and vehicle pairs (22)–(23), (32)–(34).

Both kinds are "a dual ``y`` in a polar set, and ``yᵀz ≥ 1`` for the corners of an interval": one
interval of evaluation points ``[k, k+1]`` for an obstacle (two corners), one pair of intervals
``([k, k+1] of a, [j, j+1] of b)`` for two vehicles (four corners, the paper's Theorem). The
relative vectors ``z`` are computed by the same functions for numpy arrays (initial duals,
checks) and for modelgen expressions (the NLP). All quantities here are scaled.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from modelgen.trajectory.polar import Ball, Polytope, SpaceTimeSet, box
from modelgen.trajectory.scenario import ObstacleSpec, SeparationSpec
from modelgen.trajectory.transcription import Scaling, VehicleNLP

OBSTACLE_CORNERS = ((0,), (1,))  # (18) at the interval's first point, (16) at its last
PAIR_CORNERS = ((1, 1), (0, 1), (1, 0), (0, 0))  # (22), (32), (33), (34)


@dataclass(frozen=True)
class Obstacle4D:
    """An obstacle in scaled units: ``C`` around ``(c0 + v·t, t_mid)`` over the position ``axes``."""

    name: str
    axes: tuple[str, ...]
    cset: SpaceTimeSet
    center: np.ndarray
    velocity: np.ndarray
    t_mid: float
    window: tuple[float, float] | None

    def relative(self, pos: list[Any], t: Any) -> list[Any]:
        """``z = (r − r_obs(t), t − t_obs)`` (no time entry for a permanent obstacle)."""
        z = [p - (c + v * t) for p, c, v in zip(pos, self.center, self.velocity)]
        return z + ([t - self.t_mid] if self.window is not None else [])


def _shape(kind: str, size: np.ndarray, dim: int) -> Polytope | Ball:
    if kind == "box":
        return box(size)
    if kind in ("disk", "ball"):
        return Ball(float(size[0]), dim)
    return Polytope(size)


def scaled_obstacle(spec: ObstacleSpec, scaling: Scaling) -> Obstacle4D:
    """The obstacle of a scenario in scaled units, with its space–time set."""
    L, Tr = scaling.length, scaling.time
    dim = len(spec.axes)
    space = _shape(spec.shape, spec.size / L if spec.shape != "polygon" else (spec.size - spec.center) / L, dim)
    if spec.time is None:
        cset, t_mid, window = SpaceTimeSet(space, "none"), 0.0, None
    else:
        ts, te = spec.time[0] / Tr, spec.time[1] / Tr
        cset, t_mid, window = SpaceTimeSet(space, "window", (te - ts) / 2), (ts + te) / 2, (ts, te)
    return Obstacle4D(spec.name, spec.axes, cset, spec.center / L, spec.velocity * Tr / L, t_mid, window)


@dataclass(frozen=True)
class Zone:
    """The vehicle–vehicle exclusion zone ``A`` over ``axes``; its 4-D conflict set is ``A × {0}``."""

    axes: tuple[str, ...]
    cset: SpaceTimeSet
    dual_time_bound: float
    prune: bool


def scaled_zone(spec: SeparationSpec, scaling: Scaling) -> Zone:
    """The separation zone in scaled units (a disk or a box of the separation distance)."""
    d, dim = spec.distance / scaling.length, len(spec.axes)
    space = Ball(d, dim) if spec.shape == "disk" else box(np.full(dim, d))
    bound = spec.dual_time_bound if spec.dual_time_bound > 0 else np.inf
    return Zone(spec.axes, SpaceTimeSet(space, "free"), bound, spec.prune)


def pair_relative(pa: list[Any], ta: Any, pb: list[Any], tb: Any) -> list[Any]:
    """``z = (r(a) − r(b), t(a) − t(b))``, the argument of (22) and (32)–(34)."""
    return [p - q for p, q in zip(pa, pb)] + [ta - tb]


def dot_rows(y: Any, z: list[Any]) -> Any:
    """``Σ_i y[:, i] · z_i`` for a dual family ``y`` of shape ``(M, d)``."""
    total = y[:, 0] * z[0]
    for i in range(1, len(z)):
        total = total + y[:, i] * z[i]
    return total


def add_polar_rows(m: Any, prefix: str, cset: SpaceTimeSet, y: Any, aux: Any) -> None:
    """One family per row kind of ``y ∈ C°`` (17)/(23)."""
    for label, g in cset.polar_rows(y, aux):
        m.subject_to(f"{prefix}_polar_{label}", g <= 0.0)


def add_obstacle(m: Any, veh: VehicleNLP, obs: Obstacle4D) -> tuple[Any, Any]:
    """Duals ``y_k`` (one per interval) and constraints (16), (18) for one vehicle and one obstacle."""
    ne = veh.grid.ne
    k = np.arange(ne - 1)
    prefix = f"obs_{veh.name}_{obs.name}"
    y = m.var(f"y_{prefix}", shape=(ne - 1, obs.cset.dual_dim))
    aux = m.var(f"s_{prefix}", shape=(ne - 1, 1), lb=0.0) if obs.cset.n_aux else None
    add_polar_rows(m, prefix, obs.cset, y, aux)
    for (off,) in OBSTACLE_CORNERS:
        z = obs.relative(veh.position(obs.axes, k + off), veh.time(k + off))
        m.subject_to(f"{prefix}_sep{off}", dot_rows(y, z) >= 1.0)
    return y, aux


def interval_pairs(ne_a: int, ne_b: int, window_a: tuple[float, float, float, float],
                   window_b: tuple[float, float, float, float], prune: bool) -> np.ndarray:
    """Interval pairs ``(k, j)`` to constrain, as an ``(M, 2)`` array.

    ``window = (t0, T_min, T_max, eps)``: with pruning, a pair is dropped when interval ``k`` of
    ``a`` and interval ``j`` of ``b`` cannot overlap in time for any admissible durations (with a
    margin ``eps``); such a pair can never conflict, and a dual with only a time component always
    satisfies its four constraints, so dropping it removes no feasible trajectory.
    """
    k, j = np.meshgrid(np.arange(ne_a - 1), np.arange(ne_b - 1), indexing="ij")
    k, j = k.ravel(), j.ravel()
    if not prune:
        return np.column_stack([k, j])
    lo_a, hi_a = _interval_span(ne_a, k, window_a)
    lo_b, hi_b = _interval_span(ne_b, j, window_b)
    eps = max(window_a[3], window_b[3])
    keep = (lo_a <= hi_b + eps) & (lo_b <= hi_a + eps)
    return np.column_stack([k[keep], j[keep]])


def _interval_span(ne: int, k: np.ndarray, window: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Earliest start and latest end of interval ``k`` over ``T ∈ [T_min, T_max]``."""
    t0, t_min, t_max, _ = window
    s = np.linspace(0.0, 1.0, ne)
    return t0 + s[k] * t_min, t0 + s[k + 1] * t_max


def add_pair(m: Any, va: VehicleNLP, vb: VehicleNLP, zone: Zone, pairs: np.ndarray) -> Any:
    """Duals ``y_kj(a, b)`` and the four corner constraints of the Theorem, one family per corner."""
    prefix = f"pair_{va.name}_{vb.name}"
    d = zone.cset.dual_dim
    lb = np.full((len(pairs), d), -np.inf)
    ub = np.full((len(pairs), d), np.inf)
    lb[:, -1], ub[:, -1] = -zone.dual_time_bound, zone.dual_time_bound
    y = m.var(f"y_{prefix}", shape=(len(pairs), d), lb=lb, ub=ub)
    add_polar_rows(m, prefix, zone.cset, y, None)
    for oa, ob in PAIR_CORNERS:
        ka, jb = pairs[:, 0] + oa, pairs[:, 1] + ob
        z = pair_relative(va.position(zone.axes, ka), va.time(ka), vb.position(zone.axes, jb), vb.time(jb))
        m.subject_to(f"{prefix}_c{oa}{ob}", dot_rows(y, z) >= 1.0)
    return y
