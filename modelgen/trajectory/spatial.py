"""A sweep over space–time boxes: the pairs of vehicle pieces that can come within a reach of each other.

The certificates and near pairs of the rounds, and the straight-segment check, look at pairs of
pieces of two vehicles (their evaluation intervals), and almost all of the ``N(N−1)/2`` vehicle
pairs' pieces are far apart in space or in time. Each piece is boxed: a closed time window and a
spatial box holding its points. Two pieces can only come within ``reach`` (in the zone's gauge,
``|Δr| / d`` of the 2-norm for the disk, of the max-norm for the box) when their windows overlap
and their boxes' gap is below ``reach``; those pairs are found by sorting the boxes along the one
axis of space–time on which fewest of them overlap, sweeping along it and testing the others
(:func:`close_pairs`). Callers examine the pairs found and prove the others from the bound.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

PAIR_BUDGET = 4_000_000  # candidate pairs of the sweep held at once
# Relative to 1 + (largest coordinate) / d: what a gauge computed from a box may exceed the gauge of
# the segments' own points by (a few rounding errors), and the room left for the certificates'
# closed forms (their chosen duals are exact up to errors far below it).
ROUNDING_SLACK = 1e-9
CERTIFY_SLACK = 1e-3


@dataclass(frozen=True)
class Boxes:
    """Pieces of several vehicles: owner vehicle, piece number within it, time window and spatial box.

    ``start``, ``end``: ``(P,)``; ``low``, ``high``: ``(dim, P)``. Pieces are ordered by owner,
    then piece number.
    """

    owner: np.ndarray
    piece: np.ndarray
    start: np.ndarray
    end: np.ndarray
    low: np.ndarray
    high: np.ndarray

    @property
    def scale(self) -> float:
        """The largest magnitude of a box coordinate, for bounds on rounding."""
        return float(max(np.abs(self.low).max(initial=0.0), np.abs(self.high).max(initial=0.0)))


def interval_boxes(positions: Sequence[np.ndarray], times: Sequence[np.ndarray]) -> Boxes:
    """The boxes of every vehicle's evaluation intervals: the straight segment from point ``k`` to ``k + 1``.

    ``positions[v]`` is ``(dim, ne_v)``, ``times[v]`` ``(ne_v,)`` increasing. A straight segment
    stays inside the box of its two ends, and its time window is ``[t_k, t_{k+1}]``.
    """
    points = [np.atleast_2d(np.asarray(p, dtype=float)) for p in positions]
    stamps = [np.asarray(t, dtype=float) for t in times]
    counts = np.array([max(p.shape[1] - 1, 0) for p in points], dtype=np.int64)
    dim = points[0].shape[0] if points else 0
    owner = np.repeat(np.arange(len(points), dtype=np.int64), counts)
    piece = np.arange(counts.sum(), dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
    if not counts.sum():
        empty = np.zeros(0)
        return Boxes(owner, piece, empty, empty, np.zeros((dim, 0)), np.zeros((dim, 0)))
    start = np.concatenate([t[:-1] for t in stamps])
    end = np.concatenate([t[1:] for t in stamps])
    first = np.concatenate([p[:, :-1] for p in points], axis=1)
    second = np.concatenate([p[:, 1:] for p in points], axis=1)
    return Boxes(owner, piece, start, end, np.minimum(first, second), np.maximum(first, second))


def box_gauges(boxes: Boxes, first: np.ndarray, second: np.ndarray, shape: str, distance: float) -> np.ndarray:
    """The zone gauge of the gap between the spatial boxes of pieces ``first`` and ``second``: a lower
    bound on the gauge of any two of their points (time windows not considered)."""
    total = np.zeros(len(first))
    for low, high in zip(boxes.low, boxes.high):
        gap = np.maximum(0.0, np.maximum(low[first] - high[second], low[second] - high[first]))
        if shape == "disk":
            total += gap * gap
        else:
            np.maximum(total, gap, out=total)
    return (np.sqrt(total) if shape == "disk" else total) / distance


def close_pairs(boxes: Boxes, reach: float, shape: str, distance: float, time_pad: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray]:
    """Every pair of pieces of two different vehicles whose time windows, each widened by ``time_pad``,
    overlap (closed) and whose boxes' gauge gap (:func:`box_gauges`) is below ``reach``.

    Returns the piece indices ``(first, second)`` with ``owner[first] < owner[second]``, sorted by
    owners then pieces. Every pair not returned has disjoint widened windows or a gap of at least
    ``reach``, compared in floating point on the boxes as given.
    """
    spatial_pad = max(reach, 0.0) * distance * (1.0 + 1e-12) + 1e-12 * (1.0 + boxes.scale)  # wider than the test below
    axes = [(boxes.start - time_pad, boxes.end + time_pad)] + [(low, high + spatial_pad)
                                                              for low, high in zip(boxes.low, boxes.high)]
    sweeps = [_sweep(low, high) for low, high in axes]
    order, reach_end = min(sweeps, key=lambda sweep: int((sweep[1] - np.arange(len(sweep[0])) - 1).sum()))
    found_first, found_second = [], []
    for rows, partners in _ranges(order, reach_end):
        first, second = order[rows], order[partners]
        keep = boxes.owner[first] != boxes.owner[second]
        keep &= ((boxes.start[first] - time_pad <= boxes.end[second] + time_pad)
                 & (boxes.start[second] - time_pad <= boxes.end[first] + time_pad))
        first, second = first[keep], second[keep]
        near = box_gauges(boxes, first, second, shape, distance) < reach
        found_first.append(first[near])
        found_second.append(second[near])
    first = np.concatenate(found_first) if found_first else np.zeros(0, dtype=np.int64)
    second = np.concatenate(found_second) if found_second else np.zeros(0, dtype=np.int64)
    swap = boxes.owner[first] > boxes.owner[second]
    first, second = np.where(swap, second, first), np.where(swap, first, second)
    ranked = np.lexsort((boxes.piece[second], boxes.piece[first], boxes.owner[second], boxes.owner[first]))
    return first[ranked], second[ranked]


def _sweep(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pieces sorted by ``low``, and per sorted position the end of the run of later pieces that
    start no later than this one's ``high``: the only ones whose intervals can overlap it."""
    order = np.argsort(low, kind="stable")
    ordered = low[order]
    return order, np.maximum(np.searchsorted(ordered, high[order], side="right"), np.arange(1, len(order) + 1))


def _ranges(order: np.ndarray, reach_end: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The sweep's candidate pairs as (sorted positions, partner positions), in chunks of :data:`PAIR_BUDGET`."""
    counts = reach_end - np.arange(len(order)) - 1
    total = np.cumsum(counts)
    begin = 0
    while begin < len(order):
        done = total[begin - 1] if begin else 0
        stop = max(begin + 1, int(np.searchsorted(total, done + PAIR_BUDGET, side="right")))
        stop = min(stop, len(order))
        chunk = counts[begin:stop]
        rows = np.repeat(np.arange(begin, stop), chunk)
        partners = rows + 1 + np.arange(chunk.sum()) - np.repeat(np.cumsum(chunk) - chunk, chunk)
        yield rows, partners
        begin = stop


def pair_table(boxes: Boxes, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Pairs of pieces as interval pairs ``(a, b, k, j)`` (``(M, 4)``, int64)."""
    return np.column_stack([boxes.owner[first], boxes.owner[second], boxes.piece[first], boxes.piece[second]]
                           ).astype(np.int64).reshape(-1, 4)


def present(rows: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Mask of the interval pairs ``rows`` that appear in ``table`` (both ``(M, 4)``).

    Linear in ``rows`` when they are sorted (as every table of the rounds is), plus a binary search
    per row of ``table``: the cost of a long table of rows against a short one of near pairs.
    """
    rows, table = np.asarray(rows, dtype=np.int64).reshape(-1, 4), np.asarray(table, dtype=np.int64).reshape(-1, 4)
    mask = np.zeros(len(rows), dtype=bool)
    if not len(rows) or not len(table):
        return mask
    width = int(max(rows.max(), table.max())) + 1
    row_keys, table_keys = (((t[:, 0] * width + t[:, 1]) * width + t[:, 2]) * width + t[:, 3] for t in (rows, table))
    ascending = bool(np.all(row_keys[1:] >= row_keys[:-1]))
    order = np.arange(len(rows)) if ascending else np.argsort(row_keys, kind="stable")
    ordered = row_keys[order]
    low, high = np.searchsorted(ordered, table_keys, side="left"), np.searchsorted(ordered, table_keys, side="right")
    marks = np.zeros(len(rows) + 1, dtype=np.int64)
    np.add.at(marks, low, 1)
    np.add.at(marks, high, -1)
    mask[order] = np.cumsum(marks[:-1]) > 0
    return mask


def near_interval_pairs(positions: Sequence[np.ndarray], times: Sequence[np.ndarray], shape: str, distance: float,
                        reach: float, slack: float = ROUNDING_SLACK, time_pad: float = 0.0) -> np.ndarray:
    """The interval pairs ``(a, b, k, j)`` (sorted) whose straight segments' boxes overlap in time and
    come within ``reach + slack·(1 + scale / distance)`` in the zone's gauge.

    Every other interval pair's segments keep at least ``reach`` apart over their common time
    window (none when the windows, widened by ``time_pad``, are disjoint): the slack covers the
    rounding of the segments' gauge.
    """
    boxes = interval_boxes(positions, times)
    widened = reach + slack * (1.0 + boxes.scale / distance)
    return pair_table(boxes, *close_pairs(boxes, widened, shape, distance, time_pad))


def time_pad(times: Sequence[np.ndarray]) -> float:
    """A widening of time windows far above rounding and far below any interval: windows apart by
    more are apart by a gap whose time-only certificate cannot overflow."""
    return ROUNDING_SLACK * (1.0 + max((float(np.abs(t).max(initial=0.0)) for t in times), default=0.0))
