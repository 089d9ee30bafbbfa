"""Checks that do not trust the solver: dense-grid separation, obstacle incursion, re-integration.

All in user units, from the returned node values alone. Separation is measured with the zone's
gauge (``|Δr| / d`` for a disk), so a ratio ≥ 1 means "not inside the exclusion zone"; incursion
is ``max(0, 1 − gauge)`` of the obstacle (the fraction of its size by which a point is inside),
counted only while the obstacle exists. Both are reported for the straight segments between
evaluation points (what the paper's Theorem guarantees) and for the collocation polynomials.

The dense grid: every vehicle owns its evaluation times plus ``points_per_interval`` equally spaced
times strictly inside each of its evaluation intervals (:func:`vehicle_times`), so the grid follows
non-uniform, refined evaluation points. Every vehicle is evaluated once at each owned time (of any
vehicle) at which it exists, in blocks of owners to bound memory, and each pair is gauged on the
times owned by its two vehicles: that already puts ``points_per_interval`` samples inside every
interval of both, at a cost per pair independent of the number of vehicles. Each pair's sampled
minimum is then polished on a finer grid between its neighbouring samples.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev
from scipy.integrate import solve_ivp

from modelgen.trajectory.nodes import element_of
from modelgen.trajectory.polar import Ball, Polytope, box
from modelgen.trajectory.scenario import ObstacleSpec, SeparationSpec
from modelgen.trajectory.solution import Trajectory

INTERPOLANTS = ("segment", "poly")
POINTS_PER_INTERVAL = 50
SAMPLE_BUDGET = 1_000_000  # gauge samples (vehicle × owned time) held at once by the pairwise checks
POLISH_POINTS = 41


def poly_positions(tr: Trajectory, t: np.ndarray, axes: tuple[str, ...]) -> np.ndarray:
    """``tr.poly_positions`` element by element from Chebyshev coefficients: the same polynomials,
    several times faster on many points than the dense barycentric matrix over all nodes."""
    grid = tr.grid
    to_coefficients = _to_chebyshev(grid.tau)
    rows = tr.X[tr.axis_rows(axes)]
    s = tr.s_of(t)
    element = element_of(grid.bounds, s)
    out = np.empty((len(axes), len(s)))
    for e in range(grid.n_el):
        mine = element == e
        lo, hi = grid.bounds[e], grid.bounds[e + 1]
        local = chebyshev.chebvander(2.0 * (s[mine] - lo) / (hi - lo) - 1.0, grid.nc - 1)
        out[:, mine] = (rows[:, grid.elem_nodes[e]] @ to_coefficients) @ local.T
    return out


def _to_chebyshev(tau: np.ndarray) -> np.ndarray:
    """The matrix taking an element's values at the nodes ``tau`` (on the right) to Chebyshev coefficients."""
    return np.linalg.inv(chebyshev.chebvander(tau, len(tau) - 1)).T


def _positions(tr: Trajectory, t: np.ndarray, axes: tuple[str, ...], kind: str) -> np.ndarray:
    return tr.segment_positions(t, axes) if kind == "segment" else poly_positions(tr, t, axes)


def zone_shape(spec: SeparationSpec) -> Ball | Polytope:
    """The exclusion zone in user units."""
    dim = len(spec.axes)
    return Ball(spec.distance, dim) if spec.shape == "disk" else box(np.full(dim, spec.distance))


def vehicle_times(tr: Trajectory, points_per_interval: int = POINTS_PER_INTERVAL) -> np.ndarray:
    """The times this vehicle owns in the dense grid, increasing: its evaluation times and
    ``points_per_interval`` equally spaced times strictly inside each evaluation interval."""
    s = tr.eval_fractions
    steps = np.arange(points_per_interval + 1) / (points_per_interval + 1)
    inside = s[:-1, None] + np.diff(s)[:, None] * steps[None, :]
    return tr.t0 + np.append(inside.ravel(), s[-1]) * tr.T


def interval_of(tr: Trajectory, t: np.ndarray) -> np.ndarray:
    """Index of the evaluation interval holding each time (an evaluation point opens the next one)."""
    s = (np.asarray(t, float) - tr.t0) / tr.T
    return np.clip(np.searchsorted(tr.eval_fractions, s, side="right") - 1, 0, len(tr.eval_fractions) - 2)


def _leading_gauge(shape: Ball | Polytope, difference: np.ndarray) -> np.ndarray:
    """``shape.gauge`` over the leading axis of ``difference`` (dims × ...), which keeps big arrays contiguous."""
    if isinstance(shape, Ball):
        return np.sqrt(np.einsum("i...,i...->...", difference, difference)) / shape.radius
    gauge = np.full(difference.shape[1:], -np.inf)
    for normal in shape.halfspaces()[0]:
        np.maximum(gauge, np.tensordot(normal, difference, axes=1), out=gauge)
    return gauge


def _pair_gauges(trajs: list[Trajectory], spec: SeparationSpec, kinds: tuple[str, ...],
                 points_per_interval: int) -> Iterator[tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]]:
    """Per block of owner vehicles: the owners, their times and every vehicle's gauge ratio there.

    Yields ``owners`` (B), ``times`` (B × M, each owner's :func:`vehicle_times`, padded by repeating
    its last time) and, per interpolant, ``ratios`` (N × B × M): the zone gauge of
    ``r_v(t) − r_owner(t)`` for every vehicle ``v``, infinite where ``v`` does not exist or is the
    owner. A vehicle is evaluated only at the times it exists.
    """
    shape = zone_shape(spec)
    owned = [vehicle_times(tr, points_per_interval) for tr in trajs]
    width = max(len(t) for t in owned)
    padded = np.array([np.pad(t, (0, width - len(t)), mode="edge") for t in owned])
    count, dims = len(trajs), len(spec.axes)
    block = max(1, SAMPLE_BUDGET // (count * width))
    for start in range(0, count, block):
        owners = np.arange(start, min(count, start + block))
        flat = padded[owners].ravel()
        alive = np.array([tr.exists(flat) for tr in trajs])
        apart = alive.reshape(count, len(owners), width).copy()
        apart[owners, np.arange(len(owners))] = False
        ratios = {}
        for kind in kinds:
            positions = np.full((count, dims, len(flat)), np.nan)
            for v, tr in enumerate(trajs):
                positions[v][:, alive[v]] = _positions(tr, flat[alive[v]], spec.axes, kind)
            positions = positions.reshape(count, dims, len(owners), width)
            own = positions[owners, :, np.arange(len(owners))].transpose(1, 0, 2)
            difference = (positions - own[None]).transpose(1, 0, 2, 3)
            ratios[kind] = np.where(apart, _leading_gauge(shape, difference), np.inf)
        yield owners, padded[owners], ratios


def _pair_minima(trajs: list[Trajectory], spec: SeparationSpec, kinds: tuple[str, ...], points_per_interval: int,
                 threshold: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]], list[tuple[np.ndarray, ...]]]:
    """Every pair's minimum ratio and its time, per interpolant: the dense samples' minimum, polished.

    Returns the pairs' vehicle indices ``first < second``, per interpolant ``(ratio, time)`` arrays
    over the pairs (infinite ratio and NaN time where they never coexist) and, when ``threshold``
    is given, the samples below it as ``(owner, other, time, ratio)`` arrays.
    """
    count = len(trajs)
    best = {kind: np.full((count, count), np.inf) for kind in kinds}
    when = {kind: np.full((count, count), np.nan) for kind in kinds}
    below = []
    if count > 1:
        for owners, times, ratios in _pair_gauges(trajs, spec, kinds, points_per_interval):
            for kind, ratio in ratios.items():
                worst = np.argmin(ratio, axis=2)
                best[kind][owners] = np.take_along_axis(ratio, worst[..., None], axis=2)[..., 0].T
                when[kind][owners] = np.take_along_axis(times, worst.T, axis=1)
                if threshold is not None:
                    other, block, sample = np.nonzero(ratio < threshold)
                    below.append((owners[block], other, times[block, sample], ratio[other, block, sample]))
    first, second = np.triu_indices(count, 1)
    minima = {}
    for kind in kinds:
        forward, backward = best[kind][first, second], best[kind][second, first]
        use_forward = forward <= backward
        ratio = np.where(use_forward, forward, backward)
        time = np.where(use_forward, when[kind][first, second], when[kind][second, first])
        minima[kind] = _polish(trajs, spec, kind, first, second, ratio, time, points_per_interval)
    return first, second, minima, below


def _polish(trajs: list[Trajectory], spec: SeparationSpec, kind: str, first: np.ndarray, second: np.ndarray,
            ratio: np.ndarray, time: np.ndarray, points_per_interval: int) -> tuple[np.ndarray, np.ndarray]:
    """Re-sample each pair ``POLISH_POINTS`` times between the samples either side of its sampled minimum.

    A smooth gauge's minimum lies between those two neighbours, so this divides the sampling error
    (quadratic in the spacing near a minimum above zero) by about ``((POLISH_POINTS − 1) / 2)²``, at
    a cost independent of the grid: a near miss between samples is not reported as clear.
    """
    live = np.flatnonzero(np.isfinite(ratio))
    ratio, time = ratio.copy(), np.where(np.isfinite(ratio), time, np.nan)
    if not len(live):
        return ratio, time
    pair = (first[live], second[live])
    centre = time[live]
    lo = np.maximum.reduce([np.array([trajs[v].t0 for v in side]) for side in pair])
    hi = np.minimum.reduce([np.array([trajs[v].tf for v in side]) for side in pair])
    for v, tr in enumerate(trajs):
        owned = vehicle_times(tr, points_per_interval)
        for side in pair:
            rows = np.flatnonzero(side == v)
            before = np.searchsorted(owned, centre[rows], side="left") - 1
            after = np.searchsorted(owned, centre[rows], side="right")
            lo[rows] = np.maximum(lo[rows], np.where(before >= 0, owned[np.maximum(before, 0)], -np.inf))
            hi[rows] = np.minimum(hi[rows], np.where(after < len(owned), owned[np.minimum(after, len(owned) - 1)], np.inf))
    fine = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, POLISH_POINTS)[None, :]
    positions = [np.empty((len(spec.axes), len(live), POLISH_POINTS)) for _ in pair]
    for v, tr in enumerate(trajs):
        for side, out in zip(pair, positions):
            rows = np.flatnonzero(side == v)
            out[:, rows] = _positions(tr, fine[rows].ravel(), spec.axes, kind).reshape(len(spec.axes), len(rows), POLISH_POINTS)
    gauge = _leading_gauge(zone_shape(spec), positions[0] - positions[1])
    nearest = np.argmin(gauge, axis=1)
    polished = gauge[np.arange(len(live)), nearest]
    better = polished < ratio[live]
    ratio[live[better]] = polished[better]
    time[live[better]] = fine[better, nearest[better]]
    return ratio, time


def separation(trajs: list[Trajectory], spec: SeparationSpec,
               points_per_interval: int = POINTS_PER_INTERVAL) -> dict[str, Any]:
    """Minimum separation ratio of every pair on the dense grid, for both interpolants.

    Per pair ``"a-b"``: ``segment`` and ``poly`` (the minimum ratios, infinite when the two never
    exist at the same time), ``time_of_min`` and ``time_of_min_poly`` (where they occur, or None).
    """
    first, second, minima, _ = _pair_minima(trajs, spec, INTERPOLANTS, points_per_interval)
    pairs: dict[str, dict[str, float | None]] = {}
    for index, (a, b) in enumerate(zip(first, second)):
        entry: dict[str, float | None] = {}
        for kind, key in (("segment", "time_of_min"), ("poly", "time_of_min_poly")):
            ratio, time = minima[kind][0][index], minima[kind][1][index]
            entry[kind] = float(ratio)
            entry[key] = None if np.isnan(time) else float(time)
        pairs[f"{trajs[a].name}-{trajs[b].name}"] = entry
    return {
        "min_ratio": float(minima["segment"][0].min(initial=np.inf)),
        "min_ratio_poly": float(minima["poly"][0].min(initial=np.inf)),
        "pairs": pairs,
    }


def obstacle_shape(spec: ObstacleSpec) -> Ball | Polytope:
    """The obstacle's spatial shape in user units, centred at the origin."""
    if spec.shape == "box":
        return box(spec.size)
    if spec.shape in ("disk", "ball"):
        return Ball(float(spec.size[0]), len(spec.axes))
    return Polytope(spec.size - spec.center)


def _obstacle_gauges(trajs: list[Trajectory], obstacles: tuple[ObstacleSpec, ...], kinds: tuple[str, ...],
                     points_per_interval: int) -> Iterator[tuple[int, int, np.ndarray, dict[str, np.ndarray]]]:
    """Per vehicle and obstacle: the vehicle's dense times while the obstacle exists, and the
    obstacle's gauge of each interpolant there (< 1 inside)."""
    shapes = [obstacle_shape(obs) for obs in obstacles]
    for v, tr in enumerate(trajs):
        times = vehicle_times(tr, points_per_interval)
        states = {kind: _positions(tr, times, tr.model.state_names, kind) for kind in kinds}
        for o, (obs, shape) in enumerate(zip(obstacles, shapes)):
            active = np.ones(len(times), bool) if obs.time is None else (times >= obs.time[0]) & (times <= obs.time[1])
            t = times[active]
            rows = tr.axis_rows(obs.axes)
            centre = obs.center[:, None] + obs.velocity[:, None] * t
            yield v, o, t, {kind: shape.gauge((states[kind][rows][:, active] - centre).T) for kind in kinds}


def obstacle_incursion(trajs: list[Trajectory], obstacles: tuple[ObstacleSpec, ...],
                       points_per_interval: int = POINTS_PER_INTERVAL) -> dict[str, Any]:
    """Worst incursion into each obstacle while it exists, for both interpolants, on the dense grid.

    Per entry ``"vehicle/obstacle"``: ``segment`` and ``poly`` (the worst incursions, 0 when never
    inside), ``time_of_max`` and ``time_of_max_poly`` (where the vehicle comes deepest, or closest
    when it stays out; None when the obstacle never exists during the vehicle's horizon).
    """
    out: dict[str, dict[str, float | None]] = {}
    for v, o, t, gauges in _obstacle_gauges(trajs, obstacles, INTERPOLANTS, points_per_interval):
        entry: dict[str, float | None] = {}
        for kind, key in (("segment", "time_of_max"), ("poly", "time_of_max_poly")):
            gauge = gauges[kind]
            entry[kind] = float(max(0.0, 1.0 - gauge.min())) if len(t) else 0.0
            entry[key] = float(t[np.argmin(gauge)]) if len(t) else None
        out[f"{trajs[v].name}/{obstacles[o].name}"] = entry
    return {
        "max_incursion": max((e["segment"] for e in out.values()), default=0.0),
        "max_incursion_poly": max((e["poly"] for e in out.values()), default=0.0),
        "obstacles": out,
    }


def polynomial_violations(trajs: list[Trajectory], spec: SeparationSpec | None,
                          obstacles: tuple[ObstacleSpec, ...] = (), threshold: float = 0.99,
                          points_per_interval: int = POINTS_PER_INTERVAL) -> dict[str, list[float]]:
    """Per vehicle, the sorted times where its polynomial falls short: closer than ``threshold``
    (separation ratio) to another vehicle's polynomial, or inside an obstacle while it exists.

    What refinement of evaluation points needs, on the same dense grid as :func:`separation` and
    including each pair's polished minimum, so that a pair there below ``threshold`` always shows
    up here: per vehicle, per evaluation interval of that vehicle and per other party (vehicle or
    obstacle), only the worst violating time is kept. A pair's violation is reported to both of its
    vehicles, each in its own interval. Every vehicle has an entry (empty when its polynomial is clear).
    """
    records: list[tuple[np.ndarray, ...]] = []
    count = len(trajs)
    if spec is not None and count > 1:
        first, second, minima, below = _pair_minima(trajs, spec, ("poly",), points_per_interval, threshold)
        ratio, time = minima["poly"]
        short = ratio < threshold
        below.append((first[short], second[short], time[short], ratio[short]))
        for owner, other, t, score in below:
            records.append((owner, other, t, score))
            records.append((other, owner, t, score))
    for v, o, t, gauges in _obstacle_gauges(trajs, obstacles, ("poly",), points_per_interval):
        inside = gauges["poly"] < 1.0
        records.append((np.full(inside.sum(), v), np.full(inside.sum(), count + o), t[inside], gauges["poly"][inside]))
    if not records:
        return {tr.name: [] for tr in trajs}
    vehicle, other, t, score = (np.concatenate(column) for column in zip(*records))
    interval = np.zeros(len(t), int)
    for v in np.unique(vehicle):
        mine = vehicle == v
        interval[mine] = interval_of(trajs[v], t[mine])
    order = np.lexsort((score, interval, other, vehicle))
    keys = np.column_stack([vehicle, other, interval])[order]
    leading = np.ones(len(order), bool)
    leading[1:] = np.any(keys[1:] != keys[:-1], axis=1)
    kept_vehicle, kept_time = vehicle[order][leading], t[order][leading]
    return {tr.name: np.unique(kept_time[kept_vehicle == v]).tolist() for v, tr in enumerate(trajs)}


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
    to_coefficients = _to_chebyshev(grid.tau)
    slots = np.arange(grid.n_colloc).reshape(grid.n_el, grid.nc)
    for e in range(grid.n_el):
        coefficients = (tr.U[:, slots[e]] @ to_coefficients).T   # the element's control polynomials
        lo, hi = grid.bounds[e], grid.bounds[e + 1]

        def rhs_e(t: float, state: np.ndarray, coefficients: np.ndarray = coefficients,
                  lo: float = lo, hi: float = hi) -> np.ndarray:
            s = min(max((t - tr.t0) / tr.T, lo), hi)
            u = np.clip(chebyshev.chebval(2.0 * (s - lo) / (hi - lo) - 1.0, coefficients), u_lo, u_hi)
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
