"""The rounds' certification and near pairs over every interval pair, without the spatial index.

What :func:`rounds.certification` and :func:`rounds.near_pairs` must return exactly: tests compare
the two, and ``benchmarks/outside_solver.py`` times the index against these.
"""
from __future__ import annotations

import numpy as np

from modelgen.trajectory import certify, problem, rounds
from modelgen.trajectory.solution import Trajectory


def certification(prob: problem.Problem, trajs: list[Trajectory]) -> rounds.Certification:
    """Every interval pair outside the NLP (but those of two fixed vehicles): proved from the time
    windows, else certified at ``trajs``."""
    rest, proved = _outside(prob)
    positions, times = rounds.scaled_points(prob, trajs)
    found = certify.certify(rest, positions, times, prob.scenario.separation.shape, prob.zone_distance)
    return rounds.Certification(len(prob.pairs), proved, int(found.certified.sum()), rest[~found.certified])


def near_pairs(prob: problem.Problem, trajs: list[Trajectory], margin: float) -> np.ndarray:
    """The interval pairs outside the NLP whose straight segments come within ``margin`` separations,
    each pair's clearance computed."""
    rest, _ = _outside(prob)
    if not len(rest):
        return rest
    positions, times = rounds.scaled_points(prob, trajs)
    clearance = certify.segment_clearance(rest, positions, times, prob.scenario.separation.shape,
                                          prob.zone_distance)
    return rest[clearance < margin]


def _outside(prob: problem.Problem) -> tuple[np.ndarray, int]:
    """The interval pairs outside the NLP, of two vehicles not both fixed, whose time windows can
    overlap; and how many outside it cannot."""
    every = problem.free_pairs(prob, certify.all_interval_pairs([v.ne for v in prob.vehicles]))
    outside = ~rounds.contains(prob.pairs, every)
    apart = certify.never_overlap(every, prob.eval_s, *problem.windows(prob))
    return every[outside & ~apart], int((outside & apart).sum())
