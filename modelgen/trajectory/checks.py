"""Checks that do not trust the solver: dense-grid separation, obstacle incursion, re-integration.

All in user units, from the returned node values alone. Separation is measured with the zone's
gauge (``|Δr| / d`` for a disk), so a ratio ≥ 1 means "not inside the exclusion zone"; incursion
is ``max(0, 1 − gauge)`` of the obstacle (the fraction of its size by which a point is inside),
counted only while the obstacle exists. Both are reported for the straight segments between
evaluation points (what the paper's Theorem guarantees) and for the collocation polynomials. The
pairs' separation on the straight segments is exact (each interval pair's minimum in closed form,
:func:`certify.segment_closest`); everything else is sampled on the dense grid.

The dense grid: every vehicle owns its evaluation times plus ``points_per_interval`` equally spaced
times strictly inside each of its evaluation intervals (:func:`vehicle_times`), so the grid follows
non-uniform, refined evaluation points. Each pair is gauged on the times owned by its two vehicles
(in chunks of pairs, to bound memory): that already puts ``points_per_interval`` samples inside
every interval of both, at a cost per pair independent of the number of vehicles. Each pair's
sampled minimum is then polished on a finer grid between its neighbouring samples.

Refinement only needs the pairs that come closer than its threshold. For it, the polynomials are
first bounded piece by piece (each element's polynomial re-expanded on ``BOX_PIECES`` parts, each
part boxed by its Chebyshev coefficients), and a pair whose boxes, wherever their time windows
overlap, stay at least the threshold apart is not sampled: none of its samples could fall below
it (crossing traffic of 100: about one pair in nine is sampled).

A pair's samples are also taken block by block (the samples inside one piece of an element of
either vehicle, about ``SAMPLES_PER_BLOCK`` of them), smallest box bound first, and a block whose bound exceeds the
smallest sample found (or the threshold) by more than rounding is not sampled: it can hold neither
the minimum nor a sample below the threshold, so every pair's minimum, its time and the samples
below the threshold are those of sampling every sample (``index=False``; crossing traffic of 100:
about one sample in nine is taken). Values are summed term by term, each time on its own, so that
both give the same numbers.
"""
from __future__ import annotations

from collections.abc import Iterator
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev
from scipy.integrate import solve_ivp

from modelgen.trajectory import certify, spatial
from modelgen.trajectory.nodes import element_of
from modelgen.trajectory.polar import Ball, Polytope, box
from modelgen.trajectory.scenario import ObstacleSpec, SeparationSpec
from modelgen.trajectory.solution import Trajectory

INTERPOLANTS = ("segment", "poly")
POINTS_PER_INTERVAL = 50
SAMPLE_BUDGET = 1_000_000  # gauge samples (pair × sample time) held at once by the pairwise checks
POLISH_POINTS = 41
BOX_PIECES = 8  # parts per element whose polynomial boxes rule out far pairs before sampling
SAMPLES_PER_BLOCK = 16  # about as many samples per block of a pair's samples (a piece of an element)
MAX_SAMPLE_PIECES = 32  # and at most as many pieces per element
OPENING_RANKS = 2  # blocks per pair sampled one rank at a time (smallest bounds first) before all the rest at once


class Interpolant:
    """One trajectory's collocation polynomials of some state rows, prepared once and evaluated at many times.

    The same polynomials as ``Trajectory.poly_positions``, from each element's Chebyshev
    coefficients: many times faster on many points than its dense barycentric matrix over all
    nodes. Times outside the horizon clamp to its ends, as the trajectory's own do. ``piece_bounds``
    (time windows, pieces × 2, and spatial boxes, low and high, rows × pieces) bound the polynomials
    piece by piece; they are computed when first asked for (refinement's pruning alone uses them).
    """

    def __init__(self, tr: Trajectory, axes: tuple[str, ...]):
        self.t0, self.T, self.rows, self.grid = tr.t0, tr.T, len(axes), tr.grid
        self.coefficients = tr.X[tr.axis_rows(axes)][:, tr.grid.elem_nodes] @ _to_chebyshev(tr.grid.tau)   # dims × elements × nc

    @cached_property
    def piece_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`boxes` of ``BOX_PIECES`` parts per element."""
        return self.boxes(BOX_PIECES)

    def boxes(self, parts: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each element cut into ``parts`` equal parts, each part's polynomial re-expanded in
        Chebyshev polynomials of its own (exact: it is interpolated at as many points as its
        degree allows), then bounded by ``|c_0| ± Σ_k |c_k|``, since ``|T_k| ≤ 1`` there."""
        grid, nc = self.grid, self.coefficients.shape[2]
        u = np.cos(np.pi * np.arange(nc) / max(nc - 1, 1))
        edges = np.linspace(-1.0, 1.0, parts + 1)
        x = edges[:-1, None] + np.diff(edges)[:, None] * (u[None, :] + 1.0) / 2.0          # pieces × nc
        values = self.coefficients @ chebyshev.chebvander(x.ravel(), nc - 1).T            # dims × elements × (pieces·nc)
        local = values.reshape(self.rows, -1, nc) @ _to_chebyshev(u)                      # dims × (elements·pieces) × nc
        reach = np.abs(local[:, :, 1:]).sum(axis=2)
        s = grid.bounds[:-1, None] + np.diff(grid.bounds)[:, None] * (edges[None, :] + 1.0) / 2.0   # elements × (pieces+1)
        windows = self.t0 + self.T * np.column_stack([s[:, :-1].ravel(), s[:, 1:].ravel()])
        return windows, local[:, :, 0] - reach, local[:, :, 0] + reach

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """The interpolated rows at times ``t`` (rows × len(t)).

        Each time's element polynomial is summed term by term with element-wise operations, so a
        time's value does not depend on the other times evaluated with it (a matrix product's
        rounding does): pruned and all-pairs checks sample the same numbers.
        """
        s = np.clip((np.asarray(t, float).reshape(-1) - self.t0) / self.T, 0.0, 1.0)
        bounds = self.grid.bounds
        element = element_of(bounds, s)
        lo, hi = bounds[element], bounds[element + 1]
        return _chebyshev_series(self.coefficients[:, element].transpose(2, 0, 1), 2.0 * (s - lo) / (hi - lo) - 1.0)


class Fleet:
    """Every vehicle's :class:`Interpolant` stacked, so that one call evaluates many vehicles at many
    times: ``fleet.at(vehicles, t)`` is vehicle ``vehicles[i]`` at ``t[i]``, with the numbers of each
    vehicle's own call (the same operations term by term; elements and Chebyshev terms are padded,
    with a vehicle's last element bound and with zero coefficients)."""

    CHUNK = 1 << 18  # times evaluated at once: bounds the gathered coefficients' memory

    def __init__(self, curves: list[Interpolant]):
        rows = curves[0].rows if curves else 0
        self.elements = max((c.coefficients.shape[1] for c in curves), default=1)
        terms = max((c.coefficients.shape[2] for c in curves), default=1)
        coefficients = np.zeros((terms, rows, len(curves), self.elements))
        self.bounds = np.ones((len(curves), self.elements + 1))
        for v, c in enumerate(curves):
            coefficients[:c.coefficients.shape[2], :, v, :c.coefficients.shape[1]] = c.coefficients.transpose(2, 0, 1)
            self.bounds[v, :len(c.grid.bounds)] = c.grid.bounds
        self.coefficients = coefficients.reshape(terms, rows, -1)   # terms × dims × (vehicle·elements + element)
        self.last = np.array([c.coefficients.shape[1] - 1 for c in curves], dtype=np.int64)
        self.t0 = np.array([c.t0 for c in curves], dtype=float)
        self.T = np.array([c.T for c in curves], dtype=float)

    def at(self, vehicles: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Vehicle ``vehicles[i]``'s rows at time ``t[i]`` (dims × len(t)), as :meth:`Interpolant.__call__` gives them."""
        vehicles, t = np.asarray(vehicles, dtype=np.int64).reshape(-1), np.asarray(t, float).reshape(-1)
        out = np.empty((self.coefficients.shape[1], len(t)))
        for begin in range(0, len(t), self.CHUNK):
            v, time = vehicles[begin:begin + self.CHUNK], t[begin:begin + self.CHUNK]
            s = np.clip((time - self.t0[v]) / self.T[v], 0.0, 1.0)
            element = np.zeros(len(s), dtype=np.int64)   # element_of with each vehicle's bounds
            for inner in range(1, self.elements):
                element += s >= self.bounds[v, inner]
            element = np.minimum(element, self.last[v])
            lo, hi = self.bounds[v, element], self.bounds[v, element + 1]
            out[:, begin:begin + len(time)] = _chebyshev_series(self.coefficients[:, :, v * self.elements + element],
                                                                2.0 * (s - lo) / (hi - lo) - 1.0)
        return out


def _chebyshev_series(coefficients: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``Σ_k c_k T_k(x)`` per point (coefficients terms × dims × points), summed term by term."""
    total = coefficients[0].copy()
    before, term = np.ones_like(x), x
    for k in range(1, len(coefficients)):
        total += coefficients[k] * term
        before, term = term, 2.0 * x * term - before
    return total


def _to_chebyshev(tau: np.ndarray) -> np.ndarray:
    """The matrix taking an element's values at the nodes ``tau`` (on the right) to Chebyshev coefficients."""
    return _chebyshev_inverse(tuple(np.asarray(tau, float)))


@lru_cache(maxsize=64)
def _chebyshev_inverse(tau: tuple[float, ...]) -> np.ndarray:
    """:func:`_to_chebyshev`, once per set of nodes (every vehicle and piece shares a few); read-only."""
    matrix = np.linalg.inv(chebyshev.chebvander(np.array(tau), len(tau) - 1)).T
    matrix.flags.writeable = False
    return matrix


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
        return np.sqrt(_dot(difference, difference)) / shape.radius
    gauge = np.full(difference.shape[1:], -np.inf)
    for normal in shape.halfspaces()[0]:
        np.maximum(gauge, _dot(normal, difference), out=gauge)
    return gauge


def _dot(weights: np.ndarray, difference: np.ndarray) -> np.ndarray:
    """``Σ_i weights[i]·difference[i]`` term by term (each entry's rounding independent of the array's shape)."""
    total = weights[0] * difference[0]
    for i in range(1, len(difference)):
        total = total + weights[i] * difference[i]
    return total


def _pair_gauges(trajs: list[Trajectory], spec: SeparationSpec, curves: list[Interpolant],
                 first: np.ndarray, second: np.ndarray, points_per_interval: int
                 ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per chunk of the pairs ``(first, second)``: their rows, their sample times and the gauge ratios there.

    A pair's samples are the :func:`vehicle_times` of both of its vehicles (each padded by
    repeating its last time). Yields ``rows`` (C, indices into the pairs), ``times`` (C × 2M) and
    ``ratios`` (C × 2M): the zone gauge of ``r_first(t) − r_second(t)`` on the polynomials
    ``curves``, infinite where the two do not both exist. Each vehicle is evaluated at its own
    times once, and at the other vehicle's times pair by pair.
    """
    shape = zone_shape(spec)
    owned = [vehicle_times(tr, points_per_interval) for tr in trajs]
    width = max(len(t) for t in owned)
    padded = np.array([np.pad(t, (0, width - len(t)), mode="edge") for t in owned])
    fleet = Fleet(curves)
    own = _evaluated(fleet, np.arange(len(curves)), padded)
    start_times = np.array([tr.t0 for tr in trajs]) - 1e-9
    end_times = np.array([tr.tf for tr in trajs]) + 1e-9
    chunk = max(1, SAMPLE_BUDGET // (2 * width))
    for begin in range(0, len(first), chunk):
        rows = np.arange(begin, min(len(first), begin + chunk))
        a, b = first[rows], second[rows]
        times = np.concatenate([padded[a], padded[b]], axis=1)
        alive = ((times >= np.maximum(start_times[a], start_times[b])[:, None])
                 & (times <= np.minimum(end_times[a], end_times[b])[:, None]))
        b_at_a, a_at_b = _evaluated(fleet, b, padded[a]), _evaluated(fleet, a, padded[b])
        difference = np.concatenate([own[a] - b_at_a, a_at_b - own[b]], axis=2).transpose(1, 0, 2)
        yield rows, times, np.where(alive, _leading_gauge(shape, difference), np.inf)


def _evaluated(fleet: Fleet, vehicle: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Row ``i``'s vehicle ``vehicle[i]`` at the times ``times[i]``: C × dims × M."""
    values = fleet.at(np.repeat(vehicle, times.shape[1]), times)
    return values.reshape(-1, len(vehicle), times.shape[1]).transpose(1, 0, 2)


def _lower_bounds(curves: list[Interpolant], shape: Ball | Polytope, first: np.ndarray, second: np.ndarray,
                  threshold: float, index: bool = True) -> np.ndarray:
    """A lower bound on each pair's gauge ratio: the smallest zone gauge of the gap between the
    spatial boxes of two pieces of the two vehicles whose time windows overlap (infinite when none
    do). Coarse to fine: boxes of groups of pieces first, finer ones only for the pairs whose bound
    is still below ``threshold``. With ``index`` the finest level tests only the pieces near each
    other in time (:meth:`_PieceBoxes.bounds`): the same pieces overlap, the same numbers."""
    bounds = [c.piece_bounds for c in curves]
    pieces = max(len(w) for w, _, _ in bounds)
    last = [np.minimum(np.arange(pieces), len(w) - 1) for w, _, _ in bounds]   # repeat a short vehicle's last piece
    windows = np.array([w[k] for (w, _, _), k in zip(bounds, last)])           # N × pieces × 2
    low = np.array([lo[:, k] for (_, lo, _), k in zip(bounds, last)])          # N × dims × pieces
    high = np.array([hi[:, k] for (_, _, hi), k in zip(bounds, last)])
    halfwidths = np.abs(shape.vertices).max(axis=0) if isinstance(shape, Polytope) else None
    bound = np.full(len(first), np.inf)
    live = np.arange(len(first))
    for group in (pieces, BOX_PIECES, 1):
        if group == 1 and index:
            bound[live] = _PieceBoxes(curves, BOX_PIECES, 0.0).bounds(shape, first[live], second[live], 1).min(axis=(1, 2))
            break
        cut = np.arange(0, pieces, group)
        coarse = (np.column_stack([np.minimum.reduceat(windows[:, :, 0], cut, axis=1),
                                   np.maximum.reduceat(windows[:, :, 1], cut, axis=1)]).reshape(len(curves), 2, -1),
                  np.minimum.reduceat(low, cut, axis=2), np.maximum.reduceat(high, cut, axis=2))
        bound[live] = _box_gaps(*coarse, first[live], second[live], shape, halfwidths)
        live = live[bound[live] < threshold]
    return bound


def _box_gaps(windows: np.ndarray, low: np.ndarray, high: np.ndarray, first: np.ndarray, second: np.ndarray,
              shape: Ball | Polytope, halfwidths: np.ndarray | None) -> np.ndarray:
    """Per pair, the smallest zone gauge between boxes (``low``, ``high``: N × dims × pieces) whose
    time windows (N × 2 × pieces) overlap; infinite when none do."""
    bound = np.full(len(first), np.inf)
    for i in range(windows.shape[2]):
        overlap = ((windows[first, 0, i, None] <= windows[second, 1])
                   & (windows[second, 0] <= windows[first, 1, i, None]))      # P × pieces
        gap = np.maximum(0.0, np.maximum(low[first, :, i, None] - high[second],
                                         low[second] - high[first, :, i, None]))  # P × dims × pieces
        if isinstance(shape, Ball):
            gauge = np.sqrt((gap ** 2).sum(axis=1)) / shape.radius
        else:
            gauge = (gap / halfwidths[None, :, None]).max(axis=1)   # the zone lies inside this box
        bound = np.minimum(bound, np.where(overlap, gauge, np.inf).min(axis=1))
    return bound


def _pair_minima(trajs: list[Trajectory], spec: SeparationSpec, points_per_interval: int,
                 threshold: float | None = None, index: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray], list[tuple[np.ndarray, ...]]]:
    """The pairs' minimum ratios on the polynomials and their times: the dense samples' minimum, polished.

    Without ``threshold``: every pair ``first < second``. With it: only the pairs whose lower bound
    (:func:`_lower_bounds`) is below it, since no other pair can sample below it, and also the
    samples below it as ``(first, second, time, ratio)`` arrays. Returns the pairs' vehicle indices,
    their ``(ratio, time)`` arrays (infinite ratio and NaN time where they never coexist) and the
    samples below the threshold.
    """
    first, second = np.triu_indices(len(trajs), 1)
    curves = [Interpolant(tr, spec.axes) for tr in trajs]
    if threshold is not None:
        slack = threshold * (1.0 + 1e-9)
        near = _lower_bounds(curves, zone_shape(spec), first, second, slack, index) < slack
        first, second = first[near], second[near]
    if index:
        best, when, below = _bounded_minima(trajs, spec, curves, first, second, points_per_interval, threshold)
        return first, second, _polish(trajs, spec, curves, first, second, best, when, points_per_interval), below
    best, when = np.full(len(first), np.inf), np.full(len(first), np.nan)
    below = []
    for rows, times, ratio in _pair_gauges(trajs, spec, curves, first, second, points_per_interval):
        worst = np.argmin(ratio, axis=1)
        best[rows] = ratio[np.arange(len(rows)), worst]
        when[rows] = times[np.arange(len(rows)), worst]
        if threshold is not None:
            pair, sample = np.nonzero(ratio < threshold)
            below.append((first[rows[pair]], second[rows[pair]], times[pair, sample], ratio[pair, sample]))
    return first, second, _polish(trajs, spec, curves, first, second, best, when, points_per_interval), below


class _PieceBoxes:
    """Every vehicle's polynomial pieces (:meth:`Interpolant.boxes` of ``parts`` per element), their
    time windows (widened by ``widen`` seconds) and boxes, padded to the same count by repeating a
    short vehicle's last piece, with what finds the pieces of one vehicle near a time window."""

    def __init__(self, curves: list[Interpolant], parts: int, widen: float):
        bounds = [c.boxes(parts) for c in curves]
        self.counts = np.array([len(w) for w, _, _ in bounds])
        self.pieces = int(self.counts.max())
        last = [np.minimum(np.arange(self.pieces), len(w) - 1) for w, _, _ in bounds]
        self.starts = [w[:, 0] for w, _, _ in bounds]   # each vehicle's own piece starts, not widened
        self.windows = np.array([w[k] for (w, _, _), k in zip(bounds, last)]) + np.array([-widen, widen])   # N × pieces × 2
        self.low = np.array([lo[:, k] for (_, lo, _), k in zip(bounds, last)])       # N × dims × pieces
        self.high = np.array([hi[:, k] for (_, _, hi), k in zip(bounds, last)])
        self.flat_windows = [np.ascontiguousarray(self.windows[:, :, end]).ravel() for end in (0, 1)]   # vehicle·pieces + piece
        self.flat_low = [np.ascontiguousarray(self.low[:, axis]).ravel() for axis in range(self.low.shape[1])]
        self.flat_high = [np.ascontiguousarray(self.high[:, axis]).ravel() for axis in range(self.high.shape[1])]
        self.scale = float(max(np.abs(self.low).max(initial=0.0), np.abs(self.high).max(initial=0.0)))
        # every vehicle's window ends, each vehicle shifted past the one before: one sorted array per end
        self.shift = 4.0 * (np.abs(self.windows).max(initial=0.0) + 1.0)
        shifted = self.windows + self.shift * np.arange(len(curves))[:, None, None]
        self.shifted = [np.ascontiguousarray(shifted[:, :, end]).ravel() for end in (0, 1)]
        self.search_slack = 1e-9 + 1e-13 * self.shift * len(curves)   # far above the rounding of the shifts

    def bounds(self, shape: Ball | Polytope, first: np.ndarray, second: np.ndarray, sides: int = 2) -> np.ndarray:
        """Per pair and piece of either vehicle (side × piece: ``P × sides × pieces``; side 0 is
        ``first``'s), the smallest zone gauge between the piece's box and the boxes of the other
        vehicle's pieces whose windows overlap it (infinite when none does).

        The other vehicle's pieces near a window in time are a run found by binary search (with a
        slack against rounding); each is then tested exactly."""
        halfwidths = np.abs(shape.vertices).max(axis=0) if isinstance(shape, Polytope) else None
        out = np.full((len(first), sides, self.pieces), np.inf)
        for side, (mine, other) in enumerate(((first, second), (second, first))[:sides]):
            window = self.windows[mine].reshape(-1, 2)                                       # (P·pieces) × 2
            mine, other = np.repeat(mine, self.pieces), np.repeat(other, self.pieces)
            piece_mine = np.tile(np.arange(self.pieces), len(first))
            moved = window + (self.shift * other)[:, None]
            low_piece = np.clip(np.searchsorted(self.shifted[1], moved[:, 0] - self.search_slack, side="left")
                                - other * self.pieces, 0, self.pieces)
            high_piece = np.clip(np.searchsorted(self.shifted[0], moved[:, 1] + self.search_slack, side="right")
                                 - other * self.pieces, 0, self.pieces)
            best = np.full(len(window), np.inf)
            low_mine = [self.low[mine, axis, piece_mine] for axis in range(self.low.shape[1])]
            high_mine = [self.high[mine, axis, piece_mine] for axis in range(self.low.shape[1])]
            for step in range(int((high_piece - low_piece).max(initial=0))):
                live = np.flatnonzero(low_piece + step < high_piece)
                at = other[live] * self.pieces + low_piece[live] + step    # the other vehicle's piece, flat
                overlap = (window[live, 0] <= self.flat_windows[1][at]) & (self.flat_windows[0][at] <= window[live, 1])
                total = np.zeros(len(live))
                for axis in range(self.low.shape[1]):
                    low_other, high_other = self.flat_low[axis][at], self.flat_high[axis][at]
                    gap = np.maximum(0.0, np.maximum(low_mine[axis][live] - high_other, low_other - high_mine[axis][live]))
                    if isinstance(shape, Ball):
                        total += gap * gap
                    else:
                        np.maximum(total, gap / halfwidths[axis], out=total)
                gauge = np.sqrt(total) / shape.radius if isinstance(shape, Ball) else total
                best[live] = np.minimum(best[live], np.where(overlap, gauge, np.inf))
            out[:, side] = best.reshape(len(first), self.pieces)
        return out


class _SampleBlocks:
    """Every vehicle's dense samples (its :func:`vehicle_times`, padded as :func:`_pair_gauges` pads
    them) grouped by the polynomial pieces they fall in (parts of elements holding about
    ``SAMPLES_PER_BLOCK`` samples each): a block of a pair's samples is bounded from below by its
    piece's :meth:`_PieceBoxes.bounds`."""

    def __init__(self, trajs: list[Trajectory], curves: list[Interpolant], points_per_interval: int):
        owned = [vehicle_times(tr, points_per_interval) for tr in trajs]
        self.width = max(len(t) for t in owned)
        self.times = np.array([np.pad(t, (0, self.width - len(t)), mode="edge") for t in owned])
        horizon = np.abs(self.times).max(initial=0.0)
        elements = max(c.coefficients.shape[1] for c in curves)
        parts = int(np.clip(round(np.mean([len(t) for t in owned]) / (elements * SAMPLES_PER_BLOCK)), 1, MAX_SAMPLE_PIECES))
        # windows wider than the 1e-9 by which a sample may lie outside a horizon and still count
        self.boxes = _PieceBoxes(curves, parts, 2e-9 + 1e-12 * horizon)
        self.pieces = self.boxes.pieces
        # every vehicle at its own times, once: dims × (N·width), vehicle v's from v·width on
        self.fleet = Fleet(curves)
        self.positions = self.fleet.at(np.repeat(np.arange(len(curves)), self.width), self.times)
        self.start = np.array([tr.t0 for tr in trajs]) - 1e-9   # the horizons, as _pair_gauges widens them
        self.stop = np.array([tr.tf for tr in trajs]) + 1e-9
        self.begin = np.zeros((len(trajs), self.pieces), dtype=np.int64)
        self.end = np.zeros((len(trajs), self.pieces), dtype=np.int64)
        for v, (starts, times) in enumerate(zip(self.boxes.starts, owned)):
            # the padding repeats the last sample: never a new minimum, so no block holds it
            count = len(starts)
            piece = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, count - 1)
            own = np.arange(count)
            self.begin[v, :count] = np.searchsorted(piece, own, side="left")
            self.end[v, :count] = np.searchsorted(piece, own, side="right")


def _bounded_minima(trajs: list[Trajectory], spec: SeparationSpec, curves: list[Interpolant], first: np.ndarray,
                    second: np.ndarray, points_per_interval: int, threshold: float | None
                    ) -> tuple[np.ndarray, np.ndarray, list[tuple[np.ndarray, ...]]]:
    """The dense samples' minimum of each pair and its time, as :func:`_pair_gauges` would give them,
    and the samples below ``threshold`` (if given, in the same order, each time once: the padding's
    repeats of a vehicle's last time are left out), sampling only the blocks of samples whose lower
    bound does not rule them out.

    Each pair samples its blocks in the order of their bounds; the smallest sample so far bounds
    the pair's minimum from above, and a block whose bound is larger (by more than rounding) cannot
    hold the minimum, nor a sample below ``threshold`` if its bound is not below it either. Ties
    go to the first sample in :func:`_pair_gauges`' order, as ``argmin`` gives them.
    """
    shape = zone_shape(spec)
    blocks = _SampleBlocks(trajs, curves, points_per_interval)
    size = shape.radius if isinstance(shape, Ball) else float(np.abs(shape.vertices).min())
    rounding = spatial.ROUNDING_SLACK * (1.0 + blocks.boxes.scale / size)
    bound = np.empty((len(first), 2 * blocks.pieces))
    chunk = max(1, SAMPLE_BUDGET // (8 * blocks.pieces))
    for begin in range(0, len(first), chunk):
        rows = slice(begin, begin + chunk)
        bound[rows] = blocks.boxes.bounds(shape, first[rows], second[rows]).reshape(-1, 2 * blocks.pieces)
    sizes = blocks.end - blocks.begin
    bound[np.concatenate([sizes[first], sizes[second]], axis=1) == 0] = np.inf   # an empty block holds no sample
    ranked = np.argsort(bound, axis=1, kind="stable")[:, :OPENING_RANKS]
    upper = np.full(len(first), np.inf)
    floor = -np.inf if threshold is None else threshold + rounding
    found, below = [], []
    done = np.zeros(bound.shape, dtype=bool)
    for rank in range(OPENING_RANKS + 1):
        if rank < OPENING_RANKS:
            block = np.full(bound.shape, False)
            block[np.arange(len(first)), ranked[:, rank]] = True
        else:
            block = ~done   # every block still wanted, at once
        wanted = block & np.isfinite(bound) & ((bound <= (upper + rounding)[:, None]) | (bound <= floor))
        done |= wanted
        pair, block = np.nonzero(wanted)
        if not len(pair):
            continue
        ratio, number, count = _block_samples(spec, blocks, first, second, pair, block)
        smallest, where = _run_minima(ratio, number, count)
        np.minimum.at(upper, pair, smallest)
        found.append((pair, smallest, where))
        if threshold is not None:
            low = np.flatnonzero(ratio < threshold)
            below.append((np.repeat(pair, count)[low], number[low], ratio[low]))
    best, when = np.full(len(first), np.inf), np.full(len(first), np.nan)
    if found:
        pair, smallest, where = (np.concatenate(column) for column in zip(*found))
        order = np.lexsort((where, smallest, pair))
        leading = np.ones(len(order), dtype=bool)
        leading[1:] = pair[order][1:] != pair[order][:-1]
        chosen = order[leading]
        best[pair[chosen]] = smallest[chosen]
        when[pair[chosen]] = _sample_times(blocks, first, second, pair[chosen], where[chosen])
    samples: list[tuple[np.ndarray, ...]] = []
    if threshold is not None:
        who, number, ratio = (np.concatenate(column) for column in zip(*below)) if below else (np.zeros(0, int),) * 3
        order = np.lexsort((number, who))
        who, number, ratio = who[order], number[order], ratio[order]
        samples.append((first[who], second[who], _sample_times(blocks, first, second, who, number), ratio))
    return best, when, samples


def _run_minima(ratio: np.ndarray, number: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per run of ``count`` consecutive samples (none empty): the smallest ratio and the first sample number holding it."""
    starts = np.cumsum(count) - count
    smallest = np.minimum.reduceat(ratio, starts)
    hits = np.flatnonzero(ratio == np.repeat(smallest, count))
    return smallest, number[hits[np.searchsorted(hits, starts)]]


def _sample_times(blocks: _SampleBlocks, first: np.ndarray, second: np.ndarray, pair: np.ndarray,
                  sample: np.ndarray) -> np.ndarray:
    """The time of sample ``sample`` (``side·width + position``) of each pair."""
    side, position = np.divmod(sample, blocks.width)
    return blocks.times[np.where(side == 0, first[pair], second[pair]), position]


def _block_samples(spec: SeparationSpec, blocks: _SampleBlocks, first: np.ndarray, second: np.ndarray,
                   pair: np.ndarray, block: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gauge ratios of the samples of the given (pair, block)s, block after block, each
    sample's number within its pair (``side·width + position``, the order of :func:`_pair_gauges`)
    and each block's number of samples."""
    side, piece = np.divmod(block, blocks.pieces)
    vehicle = np.where(side == 0, first[pair], second[pair])
    other = np.where(side == 0, second[pair], first[pair])
    start, count = blocks.begin[vehicle, piece], blocks.end[vehicle, piece] - blocks.begin[vehicle, piece]
    position = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
    number = np.repeat(side * blocks.width, count) + position
    flat = np.repeat(vehicle * blocks.width, count) + position        # the block's vehicle's sample, flat
    times = blocks.times.reshape(-1)[flat]
    a, b = first[pair], second[pair]
    alive = ((times >= np.repeat(np.maximum(blocks.start[a], blocks.start[b]), count))
             & (times <= np.repeat(np.minimum(blocks.stop[a], blocks.stop[b]), count)))
    own = np.take(blocks.positions, flat, axis=1)                     # the block's vehicle at its own times
    there = blocks.fleet.at(np.repeat(other, count), times)           # the other vehicle at those times
    first_side = np.repeat(side == 0, count)
    difference = np.where(first_side, own, there) - np.where(first_side, there, own)
    return np.where(alive, _leading_gauge(zone_shape(spec), difference), np.inf), number, count


def _polish(trajs: list[Trajectory], spec: SeparationSpec, curves: list[Interpolant], first: np.ndarray, second: np.ndarray,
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
    fleet = Fleet(curves)
    positions = [fleet.at(np.repeat(side, POLISH_POINTS), fine).reshape(len(spec.axes), len(live), POLISH_POINTS)
                 for side in pair]
    gauge = _leading_gauge(zone_shape(spec), positions[0] - positions[1])
    nearest = np.argmin(gauge, axis=1)
    polished = gauge[np.arange(len(live)), nearest]
    better = polished < ratio[live]
    ratio[live[better]] = polished[better]
    time[live[better]] = fine[better, nearest[better]]
    return ratio, time


def separation(trajs: list[Trajectory], spec: SeparationSpec,
               points_per_interval: int = POINTS_PER_INTERVAL, index: bool = True) -> dict[str, Any]:
    """Minimum separation ratio of every pair: exact on the straight segments, on the dense grid for the polynomials.

    Per pair ``"a-b"``: ``segment`` and ``poly`` (the minimum ratios, infinite when the two never
    exist at the same time), ``time_of_min`` and ``time_of_min_poly`` (where they occur, or None).
    ``index=False`` computes every interval pair and every sample (the same numbers, slower).
    """
    first, second, poly, _ = _pair_minima(trajs, spec, points_per_interval, index=index)
    minima = {"poly": poly, "segment": _segment_minima(trajs, spec, index)}
    pairs: dict[str, dict[str, float | None]] = {}
    for row, (a, b) in enumerate(zip(first, second)):
        entry: dict[str, float | None] = {}
        for kind, key in (("segment", "time_of_min"), ("poly", "time_of_min_poly")):
            ratio, time = minima[kind][0][row], minima[kind][1][row]
            entry[kind] = float(ratio)
            entry[key] = None if np.isnan(time) else float(time)
        pairs[f"{trajs[a].name}-{trajs[b].name}"] = entry
    return {
        "min_ratio": float(minima["segment"][0].min(initial=np.inf)),
        "min_ratio_poly": float(minima["poly"][0].min(initial=np.inf)),
        "pairs": pairs,
    }


def _segment_minima(trajs: list[Trajectory], spec: SeparationSpec, index: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Every pair's smallest ratio on the straight segments and its time (``first < second`` order):
    the closed-form minimum of each interval pair (:func:`certify.segment_closest`), then the
    smallest per pair.

    With ``index`` only the interval pairs whose time windows overlap are computed (a sweep over
    the windows): the others have no common time, so an infinite ratio that is never the smallest
    of a pair that has a common time; a pair without one gets an infinite ratio and no time.
    """
    positions = [tr.eval_states()[tr.axis_rows(spec.axes)] for tr in trajs]
    times = [tr.eval_times for tr in trajs]
    count = len(trajs)
    if index:
        boxes = spatial.interval_boxes(positions, times)
        rows = spatial.pair_table(boxes, *spatial.close_pairs(boxes, np.inf, spec.shape, spec.distance))
    else:
        rows = certify.all_interval_pairs([len(tr.eval_fractions) for tr in trajs])   # sorted by vehicle pair
    ratio, time = certify.segment_closest(rows, positions, times, spec.shape, spec.distance)
    pair = rows[:, 0] * count + rows[:, 1]
    order = np.lexsort((ratio, pair))
    leading = np.ones(len(order), bool)
    leading[1:] = pair[order][1:] != pair[order][:-1]
    best = order[leading]
    if not index:
        return ratio[best], time[best]   # every vehicle pair has interval pairs, in the order first < second
    a, b = rows[best, 0], rows[best, 1]
    at = a * count - a * (a + 1) // 2 + b - a - 1    # the pair's place in np.triu_indices order
    smallest, when = np.full(count * (count - 1) // 2, np.inf), np.full(count * (count - 1) // 2, np.nan)
    smallest[at], when[at] = ratio[best], time[best]
    return smallest, when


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
    obstacle's gauge of each interpolant there (< 1 inside); nothing, and no vehicle evaluated, without obstacles."""
    if not obstacles:
        return
    shapes = [obstacle_shape(obs) for obs in obstacles]
    for v, tr in enumerate(trajs):
        times = vehicle_times(tr, points_per_interval)
        names = tr.model.state_names
        states = {kind: tr.segment_positions(times, names) if kind == "segment" else Interpolant(tr, names)(times)
                  for kind in kinds}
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
                          points_per_interval: int = POINTS_PER_INTERVAL, index: bool = True) -> dict[str, list[float]]:
    """Per vehicle, the sorted times where its polynomial falls short: closer than ``threshold``
    (separation ratio) to another vehicle's polynomial, or inside an obstacle while it exists.

    What refinement of evaluation points needs, on the same dense grid as :func:`separation` and
    including each pair's polished minimum, so that a pair there below ``threshold`` always shows
    up here: per vehicle, per evaluation interval of that vehicle and per other party (vehicle or
    obstacle), only the worst violating time is kept. A pair's violation is reported to both of its
    vehicles, each in its own interval. Every vehicle has an entry (empty when its polynomial is clear).
    ``index=False`` samples every sample of every pair that can fall below (the same result, slower).
    """
    records: list[tuple[np.ndarray, ...]] = []
    count = len(trajs)
    if spec is not None and count > 1:
        first, second, (ratio, time), below = _pair_minima(trajs, spec, points_per_interval, threshold, index)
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
