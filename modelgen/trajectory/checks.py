"""Checks that do not trust the solver: dense-grid separation, obstacle incursion, re-integration.

All in user units, from the returned node values alone. Separation is measured with the zone's
gauge (``|Δr| / d`` for a disk), so a ratio ≥ 1 means "not inside the exclusion zone"; incursion
is ``max(0, 1 − gauge)`` of the obstacle (the fraction of its size by which a point is inside),
counted only while the obstacle exists. Both are reported for the straight segments between
evaluation points (what the paper's Theorem guarantees) and for the collocation polynomials.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from modelgen.trajectory.polar import Ball, Polytope, box
from modelgen.trajectory.scenario import ObstacleSpec, SeparationSpec
from modelgen.trajectory.solution import Trajectory

INTERPOLANTS = ("segment", "poly")


def _positions(tr: Trajectory, t: np.ndarray, axes: tuple[str, ...], kind: str) -> np.ndarray:
    return tr.segment_positions(t, axes) if kind == "segment" else tr.poly_positions(t, axes)


def zone_shape(spec: SeparationSpec) -> Ball | Polytope:
    """The exclusion zone in user units."""
    dim = len(spec.axes)
    return Ball(spec.distance, dim) if spec.shape == "disk" else box(np.full(dim, spec.distance))


def separation(trajs: list[Trajectory], spec: SeparationSpec, n: int = 4001) -> dict[str, Any]:
    """Minimum separation ratio of every pair on a common dense time grid, for both interpolants."""
    shape = zone_shape(spec)
    t = np.linspace(min(tr.t0 for tr in trajs), max(tr.tf for tr in trajs), n)
    pairs: dict[str, dict[str, float]] = {}
    for a in range(len(trajs)):
        for b in range(a + 1, len(trajs)):
            both = t[trajs[a].exists(t) & trajs[b].exists(t)]
            entry: dict[str, float | None] = {"time_of_min": None}
            for kind in INTERPOLANTS:
                if len(both) == 0:
                    entry[kind] = float("inf")
                    continue
                diff = _positions(trajs[a], both, spec.axes, kind) - _positions(trajs[b], both, spec.axes, kind)
                ratio = shape.gauge(diff.T)
                entry[kind] = float(ratio.min())
                if kind == "segment":
                    entry["time_of_min"] = float(both[np.argmin(ratio)])
            pairs[f"{trajs[a].name}-{trajs[b].name}"] = entry
    return {
        "min_ratio": min((p["segment"] for p in pairs.values()), default=float("inf")),
        "min_ratio_poly": min((p["poly"] for p in pairs.values()), default=float("inf")),
        "pairs": pairs,
    }


def obstacle_shape(spec: ObstacleSpec) -> Ball | Polytope:
    """The obstacle's spatial shape in user units, centred at the origin."""
    if spec.shape == "box":
        return box(spec.size)
    if spec.shape in ("disk", "ball"):
        return Ball(float(spec.size[0]), len(spec.axes))
    return Polytope(spec.size - spec.center)


def obstacle_incursion(trajs: list[Trajectory], obstacles: tuple[ObstacleSpec, ...], n: int = 4001) -> dict[str, Any]:
    """Worst incursion into each obstacle while it exists, for both interpolants."""
    out: dict[str, dict[str, float]] = {}
    for tr in trajs:
        for obs in obstacles:
            t = np.linspace(tr.t0, tr.tf, n)
            if obs.time is not None:
                t = t[(t >= obs.time[0]) & (t <= obs.time[1])]
            entry = {}
            for kind in INTERPOLANTS:
                if len(t) == 0:
                    entry[kind] = 0.0
                    continue
                rel = _positions(tr, t, obs.axes, kind) - (obs.center[:, None] + obs.velocity[:, None] * t)
                entry[kind] = float(max(0.0, np.max(1.0 - obstacle_shape(obs).gauge(rel.T))))
            out[f"{tr.name}/{obs.name}"] = entry
    return {
        "max_incursion": max((e["segment"] for e in out.values()), default=0.0),
        "max_incursion_poly": max((e["poly"] for e in out.values()), default=0.0),
        "obstacles": out,
    }


def reintegrate(tr: Trajectory, rtol: float = 1e-9) -> dict[str, Any]:
    """Re-integrate ``ẋ = f(x, u)`` with SciPy under the interpolated controls, element by element.

    The controls are the collocation polynomials of each element, clipped to their bounds (an
    actuator cannot exceed them, and a polynomial through bang-bang node values overshoots).

    Returns the state error at the final time, each state's error relative to its range over the
    trajectory, and the largest of those.
    """
    model, grid = tr.model, tr.grid
    limits = model.bounds(tr.params)
    u_lo = np.array([limits.get(n, (-np.inf, np.inf))[0] for n in model.control_names])
    u_hi = np.array([limits.get(n, (-np.inf, np.inf))[1] for n in model.control_names])
    x = tr.X[:, 0].astype(float)
    t_bounds = tr.t0 + grid.bounds * tr.T
    for e in range(grid.n_el):

        def rhs_e(t: float, state: np.ndarray, e: int = e) -> np.ndarray:
            s = np.clip((t - tr.t0) / tr.T, grid.bounds[e], grid.bounds[e + 1] - 1e-12)
            u = np.clip(tr.U @ grid.control_matrix(np.array([s]))[0], u_lo, u_hi)
            return np.array(model.dynamics(state, u, tr.params), dtype=float)

        sol = solve_ivp(rhs_e, (t_bounds[e], t_bounds[e + 1]), x, rtol=rtol, atol=1e-9 * (1 + np.abs(x)), method="DOP853")
        x = sol.y[:, -1]
    final = tr.X[:, -1]
    dense = tr.states_at(np.linspace(tr.t0, tr.tf, 401))
    span = np.ptp(dense, axis=1)
    floor = 1e-6 * np.maximum(1.0, np.abs(dense).max(axis=1))
    rel = np.abs(x - final) / np.maximum(span, floor)
    return {
        "final_error": dict(zip(model.state_names, np.abs(x - final).tolist())),
        "relative_error": dict(zip(model.state_names, rel.tolist())),
        "max_relative_error": float(rel.max()),
    }


def reintegration_error(trajs: list[Trajectory]) -> dict[str, Any]:
    """:func:`reintegrate` for every vehicle, and the worst relative error over all of them."""
    per = {tr.name: reintegrate(tr) for tr in trajs}
    return {"max_relative_error": max(p["max_relative_error"] for p in per.values()), "vehicles": per}
