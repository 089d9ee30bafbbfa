"""Avoidance in rounds: which interval pairs enter the NLP, which are certified outside it, and the warm start.

With ``N`` vehicles there are ``N(N−1)/2`` vehicle pairs of ``(Ne−1)²`` interval pairs each, and
almost all of them never come near each other. A round keeps the interval pairs whose straight
segments come within ``margin`` separations of each other in the current trajectories; every
other interval pair must hold a certificate at the final trajectories (a proof that its time
windows cannot overlap, or a dual satisfying the Theorem's four corner constraints, see
:mod:`certify`). Interval pairs that come near, or that no certificate covers, join the next round,
which starts from the previous round's primal-dual point. Only the pairs the spatial index finds
near are listed; the others are counted (:func:`certify.overlapping_count`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from modelgen.result import Result, WarmStart
from modelgen.trajectory import certify, problem, refine, spatial
from modelgen.trajectory.solution import Trajectory


@dataclass(frozen=True)
class Certification:
    """The interval pairs outside the NLP: how many are proved from the time windows, how many
    certified at the trajectory, and those neither covers."""

    in_nlp: int
    proved: int
    certified: int
    uncertified: np.ndarray

    @property
    def n_uncertified(self) -> int:
        return len(self.uncertified)


def scaled_points(prob: problem.Problem, trajs: list[Trajectory]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Each vehicle's scaled positions (zone axes × ne) and times at the problem's evaluation points."""
    L, Tr = prob.scaling.length, prob.scaling.time
    positions, times = [], []
    for veh, tr in zip(prob.vehicles, trajs):
        at = tr.X @ prob.grid.state_matrix(veh.eval_s).T
        positions.append(at[tr.axis_rows(prob.zone.axes)] / L)
        times.append((tr.t0 + veh.eval_s * tr.T) / Tr)
    return positions, times


def outside_nlp(prob: problem.Problem, rows: np.ndarray) -> np.ndarray:
    """Mask of the sorted interval pairs ``rows`` a trajectory must certify: not in the NLP, not of
    two fixed vehicles, and with time windows that can overlap."""
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    apart = certify.never_overlap(rows, prob.eval_s, *problem.windows(prob))
    return problem.free_rows(prob, rows) & ~apart & ~spatial.present(rows, prob.pairs)


def near_pairs(prob: problem.Problem, trajs: list[Trajectory], margin: float) -> np.ndarray:
    """The interval pairs outside the NLP (:func:`outside_nlp`) whose straight segments come within
    ``margin`` separations in ``trajs``."""
    positions, times = scaled_points(prob, trajs)
    shape, distance = prob.scenario.separation.shape, prob.zone_distance
    near = spatial.near_interval_pairs(positions, times, shape, distance, margin)
    examined = near[outside_nlp(prob, near)]
    clearance = certify.segment_clearance(examined, positions, times, shape, distance)
    return examined[clearance < margin]


def certification(prob: problem.Problem, trajs: list[Trajectory]) -> Certification:
    """Certify every interval pair outside the NLP at the trajectories ``trajs`` (but those of two fixed vehicles)."""
    intervals = np.array([max(v.ne - 1, 0) for v in prob.vehicles], dtype=np.int64)
    fixed = intervals[sorted(prob.fixed)]
    every = (intervals.sum() ** 2 - (intervals ** 2).sum() - fixed.sum() ** 2 + (fixed ** 2).sum()) // 2
    windows = problem.windows(prob)
    overlapping = certify.overlapping_count(prob.eval_s, *windows, fixed=prob.fixed)
    in_nlp = problem.free_pairs(prob, np.unique(np.asarray(prob.pairs, dtype=np.int64).reshape(-1, 4), axis=0))
    apart = certify.never_overlap(in_nlp, prob.eval_s, *windows)
    proved = every - overlapping - int(apart.sum())
    positions, times = scaled_points(prob, trajs)
    shape, distance = prob.scenario.separation.shape, prob.zone_distance
    close = spatial.near_interval_pairs(positions, times, shape, distance, 1.0 + certify.MARGIN,
                                        spatial.CERTIFY_SLACK, spatial.time_pad(times))
    examined = close[outside_nlp(prob, close)]
    found = certify.certify(examined, positions, times, shape, distance)
    uncertified = examined[~found.certified]
    rest = overlapping - int((~apart).sum())
    return Certification(len(prob.pairs), int(proved), rest - len(uncertified), uncertified)


def contains(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Mask of ``rows`` (``(M, 4)`` interval pairs) that appear in ``table``."""
    if not len(table) or not len(rows):
        return np.zeros(len(rows), dtype=bool)
    keys, wanted = _keys(table, rows)
    return np.isin(wanted, keys)


def merge(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The union of two interval-pair tables, sorted and without repeats."""
    both = np.concatenate([table.reshape(-1, 4), rows.reshape(-1, 4)]).astype(np.int64)
    return np.unique(both, axis=0)


def _keys(*tables: np.ndarray) -> list[np.ndarray]:
    """One integer per row of each table, equal exactly when the rows are equal."""
    width = int(max(t.max(initial=0) for t in tables)) + 1
    return [((t[:, 0] * width + t[:, 1]) * width + t[:, 2]) * width + t[:, 3] for t in tables]


def carry_over(old: problem.Problem, result: Result, new: problem.Problem, trajs: list[Trajectory]) -> WarmStart:
    """The previous round's primal-dual point for the next round's NLP, in the new model's flat order.

    Every variable starts from the trajectories (duals of new interval pairs at their best
    separating dual, :func:`problem.pair_duals_from`). What the old NLP also had keeps its solved
    value, its constraint multiplier and its bound multipliers: items of the same name and shape,
    the rows of every evaluation point a refinement kept (old points stay), of every interval it
    left whole, and of every interval pair of two whole intervals. Interval numbers may shift
    (interval ``k`` of the refined grid is another piece of time than interval ``k`` of the old
    one), so rows are matched by the old points and intervals they stand for. A piece of a split
    interval has other corners than the whole, so its rows start afresh: the whole's pair dual
    started a random encounter's refined NLP where Ipopt's restoration phase failed (seed 88).
    Multipliers of new rows are unknown (NaN: zero in the warm start).
    """
    rows = _RowMatch(old, new)
    problem.initialise(new, trajs, separating=True, pair_rows=rows.fresh_pairs)
    x = np.concatenate([var.init.reshape(-1) for var in new.model.variables.values()])
    lower, upper = np.full(new.model.n_vars, np.nan), np.full(new.model.n_vars, np.nan)
    old_lower, old_upper = result.lower_multipliers_flat, result.upper_multipliers_flat
    for name, var in new.model.variables.items():
        for target, source in ((x, result.x_flat), (lower, old_lower), (upper, old_upper)):
            rows.carry(target, source, name, var, old.model.variables.get(name))
    duals = np.full(new.model.n_cons, np.nan)
    for name, family in new.model.constraints.items():
        rows.carry(duals, result.duals_flat, name, family, old.model.constraints.get(name))
    return WarmStart(np.where(np.isfinite(x), x, 0.0), duals, lower, upper)


class _RowMatch:
    """Which rows of an old model's item stand for which rows of the new model's item of the same name."""

    def __init__(self, old: problem.Problem, new: problem.Problem):
        self.old, self.new = old, new
        self.points = [refine.point_map(o, n) for o, n in zip(old.eval_s, new.eval_s)]
        self.intervals = [_whole_intervals(o, n) for o, n in zip(old.eval_s, new.eval_s)]
        named = in_old_intervals(new.pairs, old.eval_s, new.eval_s)
        whole = np.flatnonzero((named[:, 2:] >= 0).all(axis=1))
        pairs_old, pairs_new = _shared_rows(old.pairs, named[whole])
        self.pairs = pairs_old, whole[pairs_new]
        self.fresh_pairs = np.setdiff1d(np.arange(len(new.pairs)), self.pairs[1])   # the rows no old row stands for
        self.positions = {v.R.name: v.index for v in new.vehicles if v.R is not None}

    def carry(self, target: np.ndarray, source: np.ndarray, name: str, item: Any, before: Any) -> None:
        """Copy the old item's values of the matched rows (all of them when nothing reshapes it)."""
        if before is None:
            return
        matched = self.matched(name)
        if matched is None:
            if before.shape == item.shape:
                target[item.start:item.start + item.size] = source[before.start:before.start + before.size]
            return
        (rows_old, rows_new), axis = matched
        target[item.start + _flat(item.shape, rows_new, axis)] = source[before.start + _flat(before.shape, rows_old, axis)]

    def matched(self, name: str) -> tuple[tuple[np.ndarray, np.ndarray], int] | None:
        """Old and new row numbers, and the axis they number; None for an item no round reshapes."""
        if name in self.new.pair_rows:
            return self.pairs, 0
        if name in self.new.point_rows:
            return self.point_rows(self.old.point_rows[name], self.new.point_rows[name]), 0
        if name in self.new.interval_rows:
            kept = self.intervals[self.new.interval_rows[name]]
            return (np.flatnonzero(kept >= 0), kept[kept >= 0]), 0
        if name in self.positions:
            at = self.points[self.positions[name]]
            return (np.arange(len(at)), at), 1
        return None

    def point_rows(self, owner_old: np.ndarray, owner_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows of a family with one row per evaluation point: each old point's row, and its row now."""
        first_new = {int(v): int(np.flatnonzero(owner_new == v)[0]) for v in np.unique(owner_new)}
        rows_new = np.empty(len(owner_old), dtype=np.int64)
        for v in np.unique(owner_old):
            mine = np.flatnonzero(owner_old == v)
            rows_new[mine] = first_new[int(v)] + self.points[int(v)]
        return np.arange(len(owner_old)), rows_new


def _flat(shape: tuple[int, ...], rows: np.ndarray, axis: int) -> np.ndarray:
    """Flat offsets of the entries of ``rows`` along ``axis`` (0, or 1 of a 2-D item) of an item of ``shape``."""
    if axis == 0:
        width = int(np.prod(shape[1:], dtype=np.int64)) if len(shape) > 1 else 1
        return (rows[:, None] * width + np.arange(width)).reshape(-1)
    return (np.arange(shape[0])[:, None] * shape[1] + rows[None, :]).reshape(-1)


def _whole_intervals(old_s: np.ndarray, new_s: np.ndarray) -> np.ndarray:
    """Per old interval, its number in the new grid when a refinement left it whole, else -1."""
    return np.array([pieces[0] if len(pieces) == 1 else -1 for pieces in refine.interval_map(old_s, new_s)],
                    dtype=np.int64)


def in_old_intervals(pairs: np.ndarray, old_s: list[np.ndarray], new_s: list[np.ndarray]) -> np.ndarray:
    """Interval pairs of a refined grid named by the old intervals they lie in; -1 for a piece of a split one."""
    if not len(pairs):
        return pairs
    table = np.full((len(new_s), max(len(s) for s in new_s) - 1), -1, dtype=np.int64)   # vehicle × new interval
    for v, (old, new) in enumerate(zip(old_s, new_s)):
        whole = _whole_intervals(old, new)
        table[v, whole[whole >= 0]] = np.flatnonzero(whole >= 0)
    named = pairs.copy()
    for side in (0, 1):
        named[:, 2 + side] = table[pairs[:, side], pairs[:, 2 + side]]
    return named


def _shared_rows(old_pairs: np.ndarray, new_pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices into the old and the new pair tables of the interval pairs both hold."""
    if not len(old_pairs) or not len(new_pairs):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    old_keys, new_keys = _keys(old_pairs, new_pairs)
    order = np.argsort(old_keys)
    at = np.searchsorted(old_keys[order], new_keys)
    at = np.minimum(at, len(order) - 1)
    found = old_keys[order][at] == new_keys
    return order[at[found]], np.flatnonzero(found)


def remap_pairs(pairs: np.ndarray, old_s: list[np.ndarray], new_s: list[np.ndarray]) -> np.ndarray:
    """The interval pairs of a refined grid that lie inside the old pairs: each old interval becomes its pieces."""
    if not len(pairs):
        return pairs
    maps = [refine.interval_map(o, n) for o, n in zip(old_s, new_s)]
    width = max(len(m) for m in maps)
    first = np.zeros((len(maps), width), dtype=np.int64)    # the old interval's first piece, per vehicle
    count = np.zeros((len(maps), width), dtype=np.int64)    # and how many pieces it has (contiguous)
    for v, pieces in enumerate(maps):
        first[v, :len(pieces)] = [p[0] for p in pieces]
        count[v, :len(pieces)] = [len(p) for p in pieces]
    for side in (0, 1):
        vehicle, interval = pairs[:, side], pairs[:, 2 + side]
        counts = count[vehicle, interval]
        within = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        pairs = np.repeat(pairs, counts, axis=0)
        pairs[:, 2 + side] = np.repeat(first[vehicle, interval], counts) + within
    return np.unique(pairs, axis=0)
