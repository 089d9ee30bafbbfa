"""Certificates for the interval pairs left out of the NLP (formulation: "constraints in rounds").

Geometry. For vehicles ``a < b`` an interval pair ``(a, b, k, j)`` joins interval ``[k, k+1]`` of
``a`` and ``[j, j+1]`` of ``b``. Its four corners are the space–time differences
``z_pq = (r_a[p] − r_b[q], t_a[p] − t_b[q])``, ``p ∈ {k, k+1}``, ``q ∈ {j, j+1}``. Moving both
vehicles along their straight segments sweeps a surface inside the convex hull ``H`` of the corners,
and a conflict is a point of it with ``Δt = 0`` and ``Δr`` inside the exclusion zone ``A`` (a disk
or ball of radius ``d``, or a box of half-width ``d``). The paper's Theorem: a dual ``y = (y_s, y_t)``
with ``y_s ∈ A°`` and ``y·z_pq ≥ 1`` at the four corners excludes every conflict, since ``y·z ≥ 1``
on all of ``H`` while ``y·(Δr, 0) = y_s·Δr < 1`` for ``Δr`` inside ``A``.

Such a ``y`` exists exactly when ``H`` misses ``A × {0}``, that is when the slice
``S = H ∩ {Δt = 0}`` misses ``A``. The corners form a parallelogram (``z(λ, μ) = z_kj + λ·α − μ·β``
with ``α``, ``β`` the two vehicles' steps in space–time), which is the swept surface itself, so
``S`` is exactly the set of relative positions at common times: the segment from ``Δr`` at the
start of the common time window to ``Δr`` at its end. A certificate therefore exists exactly when
the straight segments keep out of ``A`` (``segment_clearance ≥ 1``): for straight segments the
Theorem loses nothing. The three methods:

- time: all four ``Δt`` have one sign, so the two time windows are disjoint: ``y = (0, y_t)``;
- space: the hull of the four ``Δr`` misses ``A``, whatever the times: ``y = (y_s, 0)``;
- mixed: ``S`` misses ``A``: the best ``y_s`` against ``S``, then the ``y_t`` that maximises the
  smallest corner value (a tilted hyperplane in space–time).

For a fixed ``y_s`` the best ``y_t`` attains ``min_{x∈S} y_s·x`` (linear-programming duality), and
the best ``y_s`` against the hull of a few points is found in closed form (the direction of the
closest point for the disk, a separating axis for the box), so the methods are exact: a row is
certified exactly when its clearance is at least ``1 + margin``, up to rounding. Every candidate
is verified again from the corners, with an allowance for rounding, before it is accepted.

Everything is in scaled units and vectorised over rows, in chunks to bound memory. Internally the
row index is the last axis (``(dim, 4, rows)`` for corners), so that every reduction over the
few corners or coordinates is an element-wise operation on long contiguous vectors.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from itertools import combinations
from typing import Iterable, Iterator, Sequence

import numpy as np

SHAPES = ("disk", "box")
CORNERS = ((0, 0), (0, 1), (1, 0), (1, 1))  # (p − k, q − j) of the four corners
CORNER_PAIRS = tuple(combinations(range(4), 2))
CHUNK_ROWS = 65536
SHRINK = 1.0 - 1e-12  # y_s a hair inside the boundary of A°, so rounding cannot push it out
TIME_SAFETY = 1.0 + 1e-9  # slack on the time-only certificate's smallest corner value
ROUNDING = 4.0 * np.finfo(float).eps  # per term of a dot product, in the verification
MARGIN = 1e-6  # certificates hold with y·z ≥ 1 + MARGIN at the corners


class Kind(IntEnum):
    """Which method found a row's certificate."""

    NONE = 0
    TIME = 1
    SPACE = 2
    MIXED = 3


@dataclass(frozen=True)
class Certificates:
    """Per row: whether it is certified, the dual ``y`` (NaN where not) and the method (:class:`Kind`)."""

    certified: np.ndarray
    y: np.ndarray
    kind: np.ndarray

    def counts(self) -> dict[str, int]:
        """Number of rows per method, for reports."""
        return {k.name.lower(): int(np.count_nonzero(self.kind == k)) for k in Kind}


def all_interval_pairs(ne: Sequence[int]) -> np.ndarray:
    """Every interval pair ``(a, b, k, j)`` with ``a < b``, ordered by ``a, b, k, j``: shape ``(M, 4)``."""
    intervals = np.maximum(np.asarray(ne, dtype=np.int64) - 1, 0)
    a, b = np.triu_indices(len(intervals), 1)
    per_pair = intervals[a] * intervals[b]
    vehicle_pair = np.repeat(np.arange(len(a)), per_pair)
    local = np.arange(per_pair.sum()) - (np.cumsum(per_pair) - per_pair)[vehicle_pair]
    width = intervals[b][vehicle_pair]
    return np.column_stack([a[vehicle_pair], b[vehicle_pair], local // width, local % width]).astype(np.int64)


def never_overlap(pairs: np.ndarray, eval_s: Sequence[np.ndarray], t0: np.ndarray, duration_min: np.ndarray,
                  duration_max: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Rows whose two time windows cannot overlap for any admissible durations (a proof, not a check).

    With ``t = t0 + s·T`` and ``T ∈ [T_min, T_max]``, interval ``k`` of a vehicle starts no earlier than
    ``t0 + s[k]·T_min`` and ends no later than ``t0 + s[k+1]·T_max``. Two intervals whose spans are
    apart by more than ``eps`` never share a time, so their straight segments can never conflict.
    This is the rule of ``avoidance.interval_pairs(..., prune=True)`` with per-vehicle points.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
    earliest, latest, offset = _point_windows(eval_s, t0, duration_min, duration_max)   # gathered per row below
    a, b, k, j = pairs.T
    ia, ib = offset[a] + k, offset[b] + j
    return (earliest[ia] > latest[ib + 1] + eps) | (earliest[ib] > latest[ia + 1] + eps)


def overlapping_count(eval_s: Sequence[np.ndarray], t0: np.ndarray, duration_min: np.ndarray,
                      duration_max: np.ndarray, fixed: Iterable[int] = (), eps: float = 1e-6) -> int:
    """How many interval pairs of two vehicles, not both in ``fixed``, :func:`never_overlap` leaves:
    counted from the sorted windows, without listing the pairs.

    The windows are those of :func:`never_overlap`, with the same floating-point comparisons. A
    window ends no earlier than it starts, so of two disjoint windows exactly one starts after the
    other ends (by more than ``eps``): per window, a binary search counts those that start later.
    """
    earliest, latest, offset = _point_windows(eval_s, t0, duration_min, duration_max)
    intervals = [np.arange(offset[v], offset[v] + max(len(p) - 1, 0)) for v, p in enumerate(eval_s)]

    def overlapping(pieces: np.ndarray) -> int:
        """Pairs among the intervals ``pieces`` (point numbers of their first ends) whose windows can overlap."""
        starts = np.sort(earliest[pieces])
        later = len(starts) - np.searchsorted(starts, latest[pieces + 1] + eps, side="right")
        return len(starts) * (len(starts) - 1) // 2 - int(later.sum())

    def across(vehicles: list[int]) -> int:
        """Pairs of intervals of two different ``vehicles`` whose windows can overlap."""
        every = np.concatenate([intervals[v] for v in vehicles]) if vehicles else np.zeros(0, dtype=np.int64)
        return overlapping(every) - sum(overlapping(intervals[v]) for v in vehicles)

    return across(list(range(len(intervals)))) - across(sorted(fixed))


def _point_windows(eval_s: Sequence[np.ndarray], t0: np.ndarray, duration_min: np.ndarray, duration_max: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every evaluation point's earliest and latest time over the admissible durations, and each
    vehicle's first point."""
    s, offset = _flatten([np.asarray(v, dtype=float) for v in eval_s])
    t0, t_min, t_max = (np.asarray(v, dtype=float) for v in (t0, duration_min, duration_max))
    owner = np.repeat(np.arange(len(offset)), [len(v) for v in eval_s])
    return t0[owner] + s * t_min[owner], t0[owner] + s * t_max[owner], offset


def certify(pairs: np.ndarray, positions: Sequence[np.ndarray], times: Sequence[np.ndarray], shape: str,
            distance: float, margin: float = MARGIN) -> Certificates:
    """A dual ``y`` per row with ``y·z_pq ≥ 1 + margin`` at the four corners and ``y_s ∈ A°``.

    ``positions[a]`` has shape ``(dim, ne_a)`` and ``times[a]`` shape ``(ne_a,)`` (increasing). The
    methods run in the order time, space, mixed, each on the rows still uncertified; see the module
    docstring for the geometry. ``y`` has shape ``(M, dim + 1)``, the time component last.
    """
    _check_shape(shape)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
    points, times_flat, offset = _flatten_trajectories(positions, times)
    dim = len(points)
    y = np.full((dim + 1, len(pairs)), np.nan)
    kind = np.zeros(len(pairs), dtype=np.int8)
    for rows in _chunks(len(pairs)):
        relative, gap = _corners(pairs[rows], points, times_flat, offset)
        y[:, rows], kind[rows] = _certify_chunk(relative, gap, shape, float(distance), margin)
    return Certificates(kind != Kind.NONE, np.ascontiguousarray(y.T), kind)


def best_duals(pairs: np.ndarray, positions: Sequence[np.ndarray], times: Sequence[np.ndarray], shape: str,
               distance: float, time_bound: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the dual ``y`` (``y_s ∈ A°``, ``|y_t| ≤ time_bound``) that best separates the four
    corners, and its smallest corner value ``min_pq y·z_pq`` (at least 1 where it separates them).

    The mixed method's ``y``: ``y_s`` best against the slice ``S``, then the best ``y_t`` for it,
    clipped to the bound. Without a bound its value is the largest of any dual (``max_{y_s}
    min_{x∈S} y_s·x``, the module docstring's duality), rows in conflict included, so it is at
    least 1 exactly where the row is separated. NaN where the time windows are disjoint (``S`` is
    empty; the time method's ``y_t`` grows without bound as the windows touch). These start the
    pair duals of a row entering an NLP on the feasible side of its four constraints, or as near
    to it as one dual gets.
    """
    _check_shape(shape)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
    points, times_flat, offset = _flatten_trajectories(positions, times)
    dim = len(points)
    y = np.full((len(pairs), dim + 1), np.nan)
    value = np.full(len(pairs), np.nan)
    for rows in _chunks(len(pairs)):
        relative, gap = _corners(pairs[rows], points, times_flat, offset)
        section, exists = _simultaneous_segment(relative, gap)
        spatial, _ = _best_spatial_dual(section, [section[:, 1] - section[:, 0]], shape, distance, np.inf)
        offsets = _project(relative, spatial)
        temporal = np.clip(_best_time_dual(offsets, gap)[0], -time_bound, time_bound)
        chunk = np.vstack([spatial, temporal[None]]).T
        y[rows] = np.where(exists[:, None], chunk, np.nan)
        value[rows] = np.where(exists, (offsets + temporal * gap).min(axis=0), np.nan)
    return y, value


def corner_minimum(pairs: np.ndarray, positions: Sequence[np.ndarray], times: Sequence[np.ndarray],
                   y: np.ndarray) -> np.ndarray:
    """``min_pq y·z_pq`` per row for duals ``y`` ``(M, dim + 1)``: at least 1 where ``y`` separates the corners."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
    points, times_flat, offset = _flatten_trajectories(positions, times)
    value = np.empty(len(pairs))
    for rows in _chunks(len(pairs)):
        relative, gap = _corners(pairs[rows], points, times_flat, offset)
        dual = y[rows].T
        value[rows] = (_project(relative, dual[:-1]) + gap * dual[-1]).min(axis=0)
    return value


def segment_clearance(pairs: np.ndarray, positions: Sequence[np.ndarray], times: Sequence[np.ndarray], shape: str,
                      distance: float) -> np.ndarray:
    """Smallest zone gauge ``|Δr(t)| / d`` of the two straight segments over their common time window (:func:`segment_closest`)."""
    return segment_closest(pairs, positions, times, shape, distance)[0]


def segment_closest(pairs: np.ndarray, positions: Sequence[np.ndarray], times: Sequence[np.ndarray], shape: str,
                    distance: float) -> tuple[np.ndarray, np.ndarray]:
    """Smallest zone gauge ``|Δr(t)| / d`` of the two straight segments over their common time
    window, and the time where it occurs (NaN where the window is empty).

    ``|·|`` is the 2-norm for the disk and the max-norm for the box; below 1 the segments conflict.
    The window is ``[max(t_a[k], t_b[j]), min(t_a[k+1], t_b[j+1])]`` at these times, and ``+inf`` is
    returned where it is empty. On the window ``Δr(t)`` is affine, ``Δr = first + σ·step`` with
    ``σ ∈ [0, 1]``, so the disk's minimum is the clipped vertex of a quadratic and the box's (a
    convex piecewise-linear function) is at an end or at a kink: a coordinate's zero or a point
    where two coordinates' magnitudes meet.
    """
    _check_shape(shape)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
    points, times_flat, offset = _flatten_trajectories(positions, times)
    clearance, when = np.empty(len(pairs)), np.empty(len(pairs))
    for rows in _chunks(len(pairs)):
        a, b, k, j = pairs[rows].T
        ia, ib = offset[a] + k, offset[b] + j
        start = np.maximum(times_flat[ia], times_flat[ib])
        end = np.minimum(times_flat[ia + 1], times_flat[ib + 1])
        first = _along(points, times_flat, ia, start) - _along(points, times_flat, ib, start)
        step = _along(points, times_flat, ia, end) - _along(points, times_flat, ib, end) - first
        gauge, sigma = _disk_minimum(first, step) if shape == "disk" else _box_minimum(first, step)
        overlap = start <= end
        clearance[rows] = np.where(overlap, gauge / distance, np.inf)
        when[rows] = np.where(overlap, start + sigma * (end - start), np.nan)
    return clearance, when


def _check_shape(shape: str) -> None:
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {SHAPES}, not {shape!r}")


def _chunks(rows: int) -> list[slice]:
    return [slice(start, min(start + CHUNK_ROWS, rows)) for start in range(0, rows, CHUNK_ROWS)]


def _flatten(arrays: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate per-vehicle arrays along their last axis; ``offset[a]`` is where vehicle ``a`` starts."""
    lengths = np.array([v.shape[-1] for v in arrays], dtype=np.int64)
    return np.concatenate(arrays, axis=-1), np.cumsum(lengths) - lengths


def _flatten_trajectories(positions: Sequence[np.ndarray], times: Sequence[np.ndarray]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All evaluation points as ``(dim, n_points)``, their times, and each vehicle's first index."""
    points, offset = _flatten([np.atleast_2d(np.asarray(p, dtype=float)) for p in positions])
    times_flat, _ = _flatten([np.asarray(t, dtype=float) for t in times])
    return np.ascontiguousarray(points), times_flat, offset


def _corners(pairs: np.ndarray, points: np.ndarray, times: np.ndarray, offset: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The corners' spatial parts ``(dim, 4, M)`` and time parts ``(4, M)``, in :data:`CORNERS` order."""
    a, b, k, j = pairs.T
    index_a = np.stack([offset[a] + k + p for p, _ in CORNERS])
    index_b = np.stack([offset[b] + j + q for _, q in CORNERS])
    relative = np.stack([np.take(coordinate, index_a) - np.take(coordinate, index_b) for coordinate in points])
    return relative, np.take(times, index_a) - np.take(times, index_b)


def _project(points: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """``direction · point`` for points ``(dim, n, M)`` and one direction per row ``(dim, M)``: ``(n, M)``."""
    total = points[0] * direction[0]
    for coordinate in range(1, len(points)):
        total += points[coordinate] * direction[coordinate]
    return total


def _certify_chunk(relative: np.ndarray, gap: np.ndarray, shape: str, distance: float, margin: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Time, then space, then mixed certificates for one chunk; each verified before it is kept."""
    dim, rows = relative.shape[0], relative.shape[2]
    y = np.full((dim + 1, rows), np.nan)
    kind = np.zeros(rows, dtype=np.int8)
    target = 1.0 + margin

    def accept(candidate: np.ndarray, tried: np.ndarray, found: Kind) -> None:
        good = _verified(candidate, relative[:, :, tried], gap[:, tried], shape, distance, margin)
        y[:, tried[good]], kind[tried[good]] = candidate[:, good], found

    tried = np.flatnonzero((gap > 0).all(axis=0) | (gap < 0).all(axis=0))
    candidate = np.zeros((dim + 1, len(tried)))
    with np.errstate(over="ignore"):
        candidate[dim] = np.sign(gap[0, tried]) * target * TIME_SAFETY / np.abs(gap[:, tried]).min(axis=0)
    accept(candidate, tried, Kind.TIME)

    tried = np.flatnonzero(kind == Kind.NONE)
    corners = relative[:, :, tried]
    steps = [corners[:, 2] - corners[:, 0], corners[:, 1] - corners[:, 0]]  # a's step and minus b's step
    spatial, value = _best_spatial_dual(corners, steps, shape, distance, target)
    keep = value >= target
    accept(np.vstack([spatial[:, keep], np.zeros((1, np.count_nonzero(keep)))]), tried[keep], Kind.SPACE)

    tried = np.flatnonzero(kind == Kind.NONE)
    section, exists = _simultaneous_segment(relative[:, :, tried], gap[:, tried])
    tried, section = tried[exists], section[:, :, exists]
    spatial, _ = _best_spatial_dual(section, [section[:, 1] - section[:, 0]], shape, distance, target)
    temporal, value = _best_time_dual(_project(relative[:, :, tried], spatial), gap[:, tried])
    keep = value >= target
    accept(np.vstack([spatial[:, keep], temporal[keep]]), tried[keep], Kind.MIXED)
    return y, kind


def _verified(y: np.ndarray, relative: np.ndarray, gap: np.ndarray, shape: str, distance: float,
              margin: float) -> np.ndarray:
    """Recompute the four corner values and the polar condition; true only where both hold with margin.

    Each dot product is allowed a rounding error of :data:`ROUNDING` times the sum of its terms'
    magnitudes, and the polar gauge a relative one, so a row passes only if the exact values would.
    """
    dim = len(relative)
    spatial, temporal = y[:dim], y[dim]
    with np.errstate(invalid="ignore", over="ignore"):
        value = _project(relative, spatial) + gap * temporal
        size = _project(np.abs(relative), np.abs(spatial)) + np.abs(gap * temporal)
        corners = (value - (dim + 2) * ROUNDING * size >= 1.0 + margin).all(axis=0)
        gauge = np.sqrt((spatial * spatial).sum(axis=0)) if shape == "disk" else np.abs(spatial).sum(axis=0)
        polar = distance * gauge * (1.0 + (dim + 2) * ROUNDING) <= 1.0
    return np.isfinite(y).all(axis=0) & polar & corners


def _best_spatial_dual(vertices: np.ndarray, edges: list[np.ndarray], shape: str, distance: float, enough: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The ``y_s ∈ A°`` maximising ``min_c y_s·vertices_c`` over a segment or a parallelogram.

    The set is ``vertices[:, 0] + Σ_i λ_i·edges[i]``, ``λ ∈ [0, 1]^m``, with ``m = 1`` or ``2`` edges
    of shape ``(dim, M)`` and its ``2^m`` vertices in ``vertices`` ``(dim, 2^m, M)``. Returns ``y_s``
    (on the boundary of ``A°``, shrunk by :data:`SHRINK`) and that smallest value, which is the
    set's distance from the origin in the zone's norm divided by ``d`` (at most 0 when the set holds
    the origin). For the disk ``y_s`` points at the set's closest point; for the box it is the best
    of the separating axes, scaled to ``d·|y_s|_1 = 1``, the boundary of the 1-norm ball ``A°``. The
    box's own axes (one coordinate separates by more than ``d``) are tried first, and the others only
    on the rows where those give less than ``enough``: any certificate will do.
    """
    if shape == "disk":
        closest = _closest_to_origin(vertices[:, 0], edges)
        length = np.sqrt((closest * closest).sum(axis=0))
        with np.errstate(invalid="ignore", divide="ignore"):
            spatial = closest * np.where(length > 0, SHRINK / (distance * length), 0.0)
        return spatial, _project(vertices, spatial).min(axis=0)
    best, score = _best_coordinate(vertices, distance)
    open_rows = np.flatnonzero(~(score >= enough))
    if len(open_rows):
        other, other_score = _best_axis(vertices[:, :, open_rows], _edge_axes([e[:, open_rows] for e in edges]),
                                        distance)
        better = other_score > score[open_rows]
        best[:, open_rows[better]], score[open_rows[better]] = other[:, better], other_score[better]
    return best, score


def _best_coordinate(points: np.ndarray, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """The best box dual ``±e_i / d`` per row (one coordinate keeps its sign) and its smallest corner value."""
    lowest, highest = points.min(axis=1), points.max(axis=1)
    gaps = np.maximum(lowest, -highest)
    best = np.zeros(points.shape[::2])
    score = np.full(points.shape[2], -np.inf)
    for i, gap in enumerate(gaps):
        better = gap > score
        score[better] = gap[better]
        best[:, better] = 0.0
        best[i, better] = np.where(lowest[i, better] >= -highest[i, better], SHRINK, -SHRINK) / distance
    return best, score * (SHRINK / distance)


def _best_axis(points: np.ndarray, axes: Iterable[np.ndarray], distance: float) -> tuple[np.ndarray, np.ndarray]:
    """Of the directions ``axes`` (each ``(dim, M)``), the best box dual per row and its smallest corner value.

    Along a direction ``u`` the points' projection is ``[lowest, highest]`` and the box's is
    ``±d·|u|_1``; the dual ``±u / (d·|u|_1)`` (the sign facing the points) scores
    ``max(lowest, −highest) / (d·|u|_1)``.
    """
    best_score = np.full(points.shape[2], -np.inf)
    best = np.zeros(points.shape[::2])
    with np.errstate(invalid="ignore", divide="ignore"):
        for axis in axes:
            projection = _project(points, axis)
            lowest, highest = projection.min(axis=0), projection.max(axis=0)
            forward = lowest >= -highest
            scale = distance * np.abs(axis).sum(axis=0)
            score = np.where(forward, lowest, -highest) / scale
            better = score > best_score
            best_score[better] = score[better]
            best[:, better] = axis[:, better] * (np.where(forward[better], SHRINK, -SHRINK) / scale[better])
    return best, best_score * SHRINK


def _edge_axes(edges: list[np.ndarray]) -> Iterator[np.ndarray]:
    """The separating-axis directions ``(dim, M)`` of a segment or parallelogram and a box, besides the box's axes.

    Two convex polytopes that do not meet are separated along a face normal of one of them or, in
    3-D, a cross product of an edge of each. Besides the box's face normals (the coordinate axes)
    these are the normals of the edges (2-D) or of the parallelogram's plane (3-D) and, in 3-D, the
    cross products of the edges with the axes (the box's edges).
    """
    dim, rows = edges[0].shape
    if dim == 2:
        for edge in edges:
            yield np.stack([-edge[1], edge[0]])
        return
    if len(edges) == 2:
        yield _cross(*edges)
    zero = np.zeros(rows)
    for x, y, z in edges:
        yield np.stack([zero, z, -y])  # edge × (1, 0, 0)
        yield np.stack([-z, zero, x])  # edge × (0, 1, 0)
        yield np.stack([y, -x, zero])  # edge × (0, 0, 1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross products of ``(3, M)`` arrays, column by column."""
    return np.stack([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])


def _closest_to_origin(start: np.ndarray, edges: list[np.ndarray]) -> np.ndarray:
    """The point of ``start + Σ_i λ_i·edges[i]``, ``λ ∈ [0, 1]^m``, nearest the origin (``m`` = 1 or 2).

    For a parallelogram that is the foot of the origin on its plane when the foot is inside it,
    and otherwise the nearest point of its four sides.
    """
    if len(edges) == 1:
        return _closest_on_segment(start, edges[0])
    u, w = edges
    sides = [_closest_on_segment(origin, edge)
             for origin, edge in ((start, u), (start, w), (start + w, u), (start + u, w))]
    best = sides[0]
    best_square = (best * best).sum(axis=0)
    for side in sides[1:]:
        square = (side * side).sum(axis=0)
        closer = square < best_square
        np.copyto(best, side, where=closer)
        np.copyto(best_square, square, where=closer)
    uu, uw, ww = (u * u).sum(axis=0), (u * w).sum(axis=0), (w * w).sum(axis=0)
    ru, rw = -(start * u).sum(axis=0), -(start * w).sum(axis=0)
    determinant = uu * ww - uw * uw
    proper = determinant > 1e-12 * uu * ww
    safe = np.where(proper, determinant, 1.0)
    along_u, along_w = (ww * ru - uw * rw) / safe, (uu * rw - uw * ru) / safe
    inside = proper & (along_u >= 0) & (along_u <= 1) & (along_w >= 0) & (along_w <= 1)
    return np.where(inside, start + along_u * u + along_w * w, best)


def _closest_on_segment(start: np.ndarray, edge: np.ndarray) -> np.ndarray:
    """The point of ``start + σ·edge``, ``σ ∈ [0, 1]``, nearest the origin, for ``(dim, M)`` arrays."""
    return start + _nearest_fraction(start, edge) * edge


def _nearest_fraction(start: np.ndarray, edge: np.ndarray) -> np.ndarray:
    """The ``σ ∈ [0, 1]`` of the point of ``start + σ·edge`` nearest the origin."""
    length2 = (edge * edge).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.clip(np.where(length2 > 0, -(start * edge).sum(axis=0) / length2, 0.0), 0.0, 1.0)


def _simultaneous_segment(relative: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ends ``(dim, 2, M)`` of ``S = H ∩ {Δt = 0}`` and whether it is non-empty.

    On the parallelogram ``z(λ, μ) = z_kj + λ·(z_k+1,j − z_kj) − μ·(z_kj − z_k,j+1)`` (``λ``, ``μ``
    the fractions of a's and b's intervals) the time gap is ``g + λ·τ_a − μ·τ_b``, with ``τ_a``, ``τ_b``
    the intervals' lengths; it is zero for ``μ = (g + λ·τ_a) / τ_b``, and ``λ`` ranges over the
    part of ``[0, 1]`` where that ``μ`` is in ``[0, 1]`` (the common time window).
    """
    g, span_a, span_b = gap[0], gap[2] - gap[0], gap[0] - gap[1]
    step_a, step_b = relative[:, 2] - relative[:, 0], relative[:, 0] - relative[:, 1]
    low = np.maximum(0.0, -g / span_a)
    high = np.minimum(1.0, (span_b - g) / span_a)
    ends = []
    for fraction_a in (low, high):
        fraction_b = np.clip((g + fraction_a * span_a) / span_b, 0.0, 1.0)
        ends.append(relative[:, 0] + fraction_a * step_a - fraction_b * step_b)
    return np.stack(ends, axis=1), low <= high


def _best_time_dual(offset: np.ndarray, slope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``y_t`` maximising ``min_c (offset_c + y_t·slope_c)`` over the four corners ``(4, M)``.

    The function is concave and piecewise linear; its maximum, when finite, is where two of the
    lines cross (or anywhere, if every slope is zero, so ``y_t = 0`` is tried too). Returns ``y_t``
    and the maximum.
    """
    best_time = np.zeros(offset.shape[1])
    best_value = offset.min(axis=0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for c, e in CORNER_PAIRS:
            difference = slope[c] - slope[e]
            trial = np.where(difference != 0, (offset[e] - offset[c]) / difference, 0.0)
            value = (offset + trial * slope).min(axis=0)
            better = value > best_value
            best_time = np.where(better, trial, best_time)
            best_value = np.where(better, value, best_value)
    return best_time, best_value


def _along(points: np.ndarray, times: np.ndarray, index: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Positions ``(dim, M)`` at times ``t`` on the straight segments from point ``index`` to ``index + 1``."""
    fraction = (t - times[index]) / (times[index + 1] - times[index])
    start = np.take(points, index, axis=1)
    return start + fraction * (np.take(points, index + 1, axis=1) - start)


def _disk_minimum(first: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``min_{σ∈[0,1]} |first + σ·step|_2`` for ``(dim, M)`` arrays, and its ``σ``: the clipped vertex of a quadratic."""
    sigma = _nearest_fraction(first, step)
    closest = first + sigma * step
    return np.sqrt((closest * closest).sum(axis=0)), sigma


def _box_minimum(first: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``min_{σ∈[0,1]} |first + σ·step|_∞`` for ``(dim, M)`` arrays, and its ``σ``: at the ends or a possible kink."""
    dim = len(first)
    best, best_sigma = np.abs(first).max(axis=0), np.zeros(first.shape[1])
    with np.errstate(invalid="ignore", divide="ignore"):
        trials = [np.ones(first.shape[1])] + [-first[i] / step[i] for i in range(dim)]
        for i, j in combinations(range(dim), 2):
            trials.append((first[j] - first[i]) / (step[i] - step[j]))
            trials.append(-(first[j] + first[i]) / (step[i] + step[j]))
    for trial in trials:
        sigma = np.clip(np.nan_to_num(trial, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
        value = np.abs(first + sigma * step).max(axis=0)
        better = value < best
        best, best_sigma = np.where(better, value, best), np.where(better, sigma, best_sigma)
    return best, best_sigma
