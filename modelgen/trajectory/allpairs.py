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
    every = problem.free_pairs(prob, certify.all_interval_pairs([v.ne for v in prob.vehicles]))
    outside = ~rounds.contains(prob.pairs, every)
    proved = outside & certify.never_overlap(every, prob.eval_s, *problem.windows(prob))
    rest = every[outside & ~proved]
    positions, times = rounds.scaled_points(prob, trajs)
    found = certify.certify(rest, positions, times, prob.scenario.separation.shape, prob.zone_distance)
    return rounds.Certification(len(prob.pairs), int(proved.sum()), int(found.certified.sum()), rest[~found.certified],
                                rest)


def near_pairs(prob: problem.Problem, trajs: list[Trajectory], rows: np.ndarray, margin: float) -> np.ndarray:
    """The rows whose straight segments come within ``margin`` separations, each row's clearance computed."""
    if not len(rows):
        return rows
    positions, times = rounds.scaled_points(prob, trajs)
    clearance = certify.segment_clearance(rows, positions, times, prob.scenario.separation.shape,
                                          prob.zone_distance)
    return rows[clearance < margin]
