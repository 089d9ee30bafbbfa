"""Refinement of evaluation points where the collocation polynomials fall short.

The paper's guarantee covers the straight segments between evaluation points, but vehicles fly the
polynomials, which can bulge between two points. Its Theorem holds for any interval between two
evaluation points, so points may be added wherever :func:`checks.polynomial_violations` finds the
polynomials too close, and only there: the number of interval pairs grows with the square of the
number of intervals. The old points are kept exactly, so every new interval lies inside an old one
(:func:`interval_map`) and constraints on old intervals carry over to their pieces.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from modelgen.trajectory.solution import Trajectory

MIN_SPACING = 1e-3
CLEARANCE = 0.125


def refine_eval_points(eval_s: Sequence[np.ndarray], trajs: Sequence[Trajectory],
                       violations: Mapping[str, Sequence[float]],
                       min_spacing: float = MIN_SPACING) -> list[np.ndarray]:
    """New evaluation points (normalised time) per vehicle: each interval holding a violating time
    of that vehicle is split, the others are kept as they are.

    ``eval_s[a]`` are vehicle ``a``'s current points; ``violations`` maps vehicle names to times
    (user units, as :func:`checks.polynomial_violations` returns them). See :func:`split_points`
    for where an interval is split and why no interval becomes shorter than ``min_spacing``.
    """
    if len(eval_s) != len(trajs):
        raise ValueError(f"{len(eval_s)} sets of evaluation points for {len(trajs)} vehicles")
    refined = []
    for points, tr in zip(eval_s, trajs):
        points = _checked(points)
        s = (np.asarray(violations.get(tr.name, ()), float) - tr.t0) / tr.T
        s = np.clip(s[(s >= -1e-9) & (s <= 1.0 + 1e-9)], 0.0, 1.0)
        interval = np.clip(np.searchsorted(points, s, side="right") - 1, 0, len(points) - 2)
        added = [split_points(points[k], points[k + 1], s[interval == k], min_spacing) for k in np.unique(interval)]
        refined.append(np.union1d(points, np.concatenate([np.empty(0), *added])))
    return refined


def split_points(lo: float, hi: float, violating: np.ndarray, min_spacing: float = MIN_SPACING) -> np.ndarray:
    """Where to split the interval ``[lo, hi]`` that holds the ``violating`` points.

    A violating point in the middle half of the interval is a split point itself (it then becomes
    an evaluation point, where the NLP enforces the separation); one nearer an end is replaced by
    the midpoint (splitting there would leave a sliver). Split points are kept at least
    ``max(min_spacing, CLEARANCE·(hi − lo))`` from each other and from the ends, so the midpoint is
    the fallback and an interval shorter than ``2·min_spacing`` is not split at all.
    """
    length, middle = hi - lo, (lo + hi) / 2.0
    violating = np.sort(np.asarray(violating, float))
    candidates = np.where(np.abs(violating - middle) <= length / 4.0, violating, middle)
    clearance = max(min_spacing, CLEARANCE * length)
    accepted = [lo, hi]

    def clear(point: float) -> bool:
        return min(abs(point - p) for p in accepted) >= clearance

    for point in candidates:
        if clear(point):
            accepted.append(point)
    if len(accepted) == 2 and clear(middle):
        accepted.append(middle)
    return np.sort(np.array(accepted[2:]))


def interval_map(old_s: np.ndarray, new_s: np.ndarray) -> list[np.ndarray]:
    """For each old interval ``k``, the indices of the new intervals lying inside it (increasing).

    ``new_s`` must contain every old point: an interval-pair constraint on old interval ``k`` then
    carries over to each of its pieces.
    """
    position = point_map(old_s, new_s)
    return [np.arange(position[k], position[k + 1]) for k in range(len(old_s) - 1)]


def point_map(old_s: np.ndarray, new_s: np.ndarray) -> np.ndarray:
    """The index in ``new_s`` of every old evaluation point (a refinement keeps them all)."""
    old_s, new_s = _checked(old_s), _checked(new_s)
    position = np.clip(np.searchsorted(new_s, old_s - 1e-12), 0, len(new_s) - 1)
    if np.any(np.abs(new_s[position] - old_s) > 1e-12):
        raise ValueError("the new evaluation points must contain every old one")
    return position


def _checked(points: np.ndarray) -> np.ndarray:
    """``points`` as a float array, checked to be increasing from 0 to 1."""
    points = np.asarray(points, float)
    if points.ndim != 1 or len(points) < 2 or points[0] != 0.0 or points[-1] != 1.0 or np.any(np.diff(points) <= 0):
        raise ValueError(f"evaluation points must increase from 0 to 1, got {points}")
    return points
