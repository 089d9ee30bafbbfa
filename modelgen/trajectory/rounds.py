"""Avoidance in rounds: which interval pairs enter the NLP, which are certified outside it, and the warm start.

With ``N`` vehicles there are ``N(N−1)/2`` vehicle pairs of ``(Ne−1)²`` interval pairs each, and
almost all of them never come near each other. A round keeps the interval pairs whose straight
segments come within ``margin`` separations of each other in the current trajectories; every
other interval pair must hold a certificate at the final trajectories (a proof that its time
windows cannot overlap, or a dual satisfying the Theorem's four corner constraints, see
:mod:`certify`). Interval pairs that come near, or that no certificate covers, join the next round,
which starts from the previous round's primal-dual point.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from modelgen.result import Result
from modelgen.trajectory import certify, problem, refine
from modelgen.trajectory.solution import Trajectory


@dataclass(frozen=True)
class Certification:
    """The interval pairs outside the NLP: how many are proved, certified at the trajectory, or neither.

    ``outside`` holds those whose time windows can overlap: the ones a trajectory had to certify.
    """

    in_nlp: int
    proved: int
    certified: int
    uncertified: np.ndarray
    outside: np.ndarray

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


def candidates(prob: problem.Problem) -> np.ndarray:
    """Every interval pair that could ever conflict: all of them less those whose time windows can never overlap."""
    every = certify.all_interval_pairs([v.ne for v in prob.vehicles])
    return every[~certify.never_overlap(every, prob.eval_s, *problem.windows(prob))]


def near_pairs(prob: problem.Problem, trajs: list[Trajectory], rows: np.ndarray, margin: float) -> np.ndarray:
    """The rows whose straight segments come within ``margin`` separations in ``trajs``."""
    if not len(rows):
        return rows
    positions, times = scaled_points(prob, trajs)
    clearance = certify.segment_clearance(rows, positions, times, prob.scenario.separation.shape,
                                          prob.zone_distance)
    return rows[clearance < margin]


def certification(prob: problem.Problem, trajs: list[Trajectory]) -> Certification:
    """Certify every interval pair outside the NLP at the trajectories ``trajs``."""
    every = certify.all_interval_pairs([v.ne for v in prob.vehicles])
    outside = ~contains(prob.pairs, every)
    proved = outside & certify.never_overlap(every, prob.eval_s, *problem.windows(prob))
    rest = every[outside & ~proved]
    positions, times = scaled_points(prob, trajs)
    found = certify.certify(rest, positions, times, prob.scenario.separation.shape, prob.zone_distance)
    return Certification(len(prob.pairs), int(proved.sum()), int(found.certified.sum()), rest[~found.certified],
                         rest)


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


def carry_over(old: problem.Problem, result: Result, new: problem.Problem, trajs: list[Trajectory]) -> np.ndarray:
    """The previous round's primal point for the next round's NLP, in the new model's flat order.

    Every variable starts from the trajectories (duals of new interval pairs from a separating
    direction); variables of the same name and shape keep their solved values, and so does the
    pair dual of every interval pair of the old NLP whose two intervals a refinement left whole.
    Their numbers may shift (interval ``k`` of the refined grid is another piece of time than
    interval ``k`` of the old one), so pairs are matched by the old intervals they lie in. A piece
    of a split interval has other corners than the whole, so its dual starts afresh from the
    trajectories: the whole's dual started a random encounter's refined NLP where Ipopt's
    restoration phase failed (seed 88).
    """
    problem.initialise(new, trajs)
    x = np.empty(new.model.n_vars)
    named = in_old_intervals(new.pairs, old.eval_s, new.eval_s)
    whole = np.flatnonzero((named[:, 2:] >= 0).all(axis=1))
    rows_old, rows_new = _shared_rows(old.pairs, named[whole])
    rows_new = whole[rows_new]
    for name, var in new.model.variables.items():
        x[var.start:var.start + var.size] = var.init.reshape(-1)
        before = old.model.variables.get(name)
        if before is None:
            continue
        if name == "y_pairs":
            _copy_rows(x, result.x_flat, var, before, rows_old, rows_new)
        elif before.shape == var.shape:
            x[var.start:var.start + var.size] = result.x_flat[before.start:before.start + before.size]
    return np.where(np.isfinite(x), x, 0.0)


def in_old_intervals(pairs: np.ndarray, old_s: list[np.ndarray], new_s: list[np.ndarray]) -> np.ndarray:
    """Interval pairs of a refined grid named by the old intervals they lie in; -1 for a piece of a split one."""
    if not len(pairs):
        return pairs
    table = np.full((len(new_s), max(len(s) for s in new_s) - 1), -1, dtype=np.int64)   # vehicle × new interval
    for v, (old, new) in enumerate(zip(old_s, new_s)):
        for k, pieces in enumerate(refine.interval_map(old, new)):
            if len(pieces) == 1:
                table[v, pieces[0]] = k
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


def _copy_rows(target: np.ndarray, source: np.ndarray, new_item: Any, old_item: Any, rows_old: np.ndarray,
               rows_new: np.ndarray) -> None:
    """Copy whole rows of a variable laid out one row per interval pair (the pair duals)."""
    width = int(np.prod(new_item.shape[1:], dtype=np.int64)) if len(new_item.shape) > 1 else 1
    columns = np.arange(width)
    target[new_item.start + (rows_new[:, None] * width + columns).reshape(-1)] = \
        source[old_item.start + (rows_old[:, None] * width + columns).reshape(-1)]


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
