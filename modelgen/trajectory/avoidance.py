"""Avoidance constraints: 4-D obstacles (16)–(18) and vehicle pairs (22)–(23), (32)–(34).

Both kinds are "a dual ``y`` in a polar set, and ``yᵀz ≥ 1`` for the corners of an interval": one
interval of evaluation points ``[k, k+1]`` for an obstacle (two corners), one pair of intervals
``([k, k+1] of a, [j, j+1] of b)`` for two vehicles (four corners, the paper's Theorem). The
relative vectors ``z`` are computed by the same functions for numpy arrays (initial duals,
checks) and for modelgen expressions (the NLP). All quantities here are scaled.

All interval pairs of all vehicle pairs form one table of rows ``(a, b, k, j)`` and one family
per corner, the way AMPL declares ``subject to c {(a,b,k,j) in PAIRS}: ...``: positions and times
of every vehicle are gathered by model-wide variable indices.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import modelgen as mg
from modelgen.model.expr import VarRef
from modelgen.trajectory import certify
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
    ne = veh.ne
    k = np.arange(ne - 1)
    prefix = f"obs_{veh.name}_{obs.name}"
    y = m.var(f"y_{prefix}", shape=(ne - 1, obs.cset.dual_dim))
    aux = m.var(f"s_{prefix}", shape=(ne - 1, 1), lb=0.0) if obs.cset.n_aux else None
    add_polar_rows(m, prefix, obs.cset, y, aux)
    for (off,) in OBSTACLE_CORNERS:
        z = obs.relative(veh.position(obs.axes, k + off), veh.time(k + off))
        m.subject_to(f"{prefix}_sep{off}", dot_rows(y, z) >= 1.0)
    return y, aux


def interval_pairs(eval_s: list[np.ndarray], t0: np.ndarray, duration_min: np.ndarray, duration_max: np.ndarray,
                   prune: bool, eps: float = 1e-6) -> np.ndarray:
    """Every interval pair ``(a, b, k, j)``, ``a < b``, as an ``(M, 4)`` array (the paper's all-pairs NLP).

    With pruning, a pair is dropped when interval ``k`` of ``a`` and interval ``j`` of ``b`` cannot
    overlap in time for any admissible durations (with a margin ``eps``); such a pair can never
    conflict, and a dual with only a time component always satisfies its four constraints, so
    dropping it removes no feasible trajectory.
    """
    pairs = certify.all_interval_pairs([len(s) for s in eval_s])
    if prune and len(pairs):
        pairs = pairs[~certify.never_overlap(pairs, eval_s, t0, duration_min, duration_max, eps)]
    return pairs


class EvalTable:
    """Positions and times at the evaluation points of all vehicles, gathered by global row numbers.

    Row ``offsets[a] + k`` is evaluation point ``k`` of vehicle ``a``; ``position(axis, rows)`` and
    ``time(rows)`` are one expression each for any mix of vehicles.
    """

    def __init__(self, m: Any, vehicles: list[VehicleNLP], axes: tuple[str, ...], T: Any):
        self.model, self.axes, self.T = m, axes, T
        self.offsets = np.concatenate([[0], np.cumsum([v.ne for v in vehicles])]).astype(np.int64)
        self.vehicle = np.concatenate([np.full(v.ne, v.index) for v in vehicles])
        self.s = np.concatenate([v.eval_s for v in vehicles])
        self.t0 = np.concatenate([np.full(v.ne, v.t0) for v in vehicles])
        self.terms = {axis: _stack([v.position_terms(axis) for v in vehicles]) for axis in axes}

    def rows(self, vehicle: np.ndarray, k: np.ndarray) -> np.ndarray:
        return self.offsets[vehicle] + k

    def position(self, axis: str, rows: np.ndarray) -> Any:
        index, weights = self.terms[axis]
        if index.shape[1] == 1:
            return VarRef(index[rows, 0], self.model)
        return mg.sum(weights[rows] * VarRef(index[rows], self.model), axis=-1)

    def time(self, rows: np.ndarray) -> Any:
        return self.t0[rows] + self.s[rows] * self.T[self.vehicle[rows]]


def _stack(terms: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate per-vehicle ``(index, weights)`` tables, padding narrower ones with zero weights."""
    width = max(index.shape[1] for index, _ in terms)
    index = np.concatenate([np.pad(i, ((0, 0), (0, width - i.shape[1])), mode="edge") for i, _ in terms])
    weights = np.concatenate([np.pad(w, ((0, 0), (0, width - w.shape[1]))) for _, w in terms])
    return index, weights


def add_pairs(m: Any, table: EvalTable, zone: Zone, pairs: np.ndarray) -> Any:
    """Duals ``y`` (one per row of ``pairs``) and the four corner families of the Theorem for all rows at once."""
    d = zone.cset.dual_dim
    lb = np.full((len(pairs), d), -np.inf)
    ub = np.full((len(pairs), d), np.inf)
    lb[:, -1], ub[:, -1] = -zone.dual_time_bound, zone.dual_time_bound
    y = m.var("y_pairs", shape=(len(pairs), d), lb=lb, ub=ub)
    add_polar_rows(m, "pairs", zone.cset, y, None)
    for oa, ob in PAIR_CORNERS:
        ra, rb = table.rows(pairs[:, 0], pairs[:, 2] + oa), table.rows(pairs[:, 1], pairs[:, 3] + ob)
        z = pair_relative([table.position(x, ra) for x in zone.axes], table.time(ra),
                          [table.position(x, rb) for x in zone.axes], table.time(rb))
        m.subject_to(f"pairs_c{oa}{ob}", dot_rows(y, z) >= 1.0)
    return y
