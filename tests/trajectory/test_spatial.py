"""The spatial index: the pairs it finds, and the rounds' tables it prunes, equal the all-pairs ones exactly."""
from dataclasses import replace

import numpy as np
import pytest

from modelgen.scenarios import generators
from modelgen.trajectory import allpairs, certify, problem, rounds, spatial
from modelgen.trajectory.pipeline import initial_guesses
from modelgen.trajectory.scenario import parse

SHAPES = certify.SHAPES


def _brute_close(boxes, reach, shape, distance, time_pad):
    """Every pair of pieces of two vehicles, tested one by one."""
    found = []
    for p in range(len(boxes.owner)):
        for q in range(len(boxes.owner)):
            if boxes.owner[p] >= boxes.owner[q]:
                continue
            overlap = (boxes.start[p] - time_pad <= boxes.end[q] + time_pad
                       and boxes.start[q] - time_pad <= boxes.end[p] + time_pad)
            gap = np.maximum(0.0, np.maximum(boxes.low[:, p] - boxes.high[:, q], boxes.low[:, q] - boxes.high[:, p]))
            gauge = (np.sqrt((gap * gap).sum()) if shape == "disk" else gap.max(initial=0.0)) / distance
            if overlap and gauge < reach:
                found.append((boxes.owner[p], boxes.owner[q], boxes.piece[p], boxes.piece[q]))
    return np.array(sorted(found), dtype=np.int64).reshape(-1, 4)


def _lattice_vehicles(rng, vehicles, dim, ne_range=(2, 7)):
    """Vehicles on an integer lattice with integer times, so that many gaps equal the reach exactly."""
    ne = rng.integers(*ne_range, vehicles)
    positions = [rng.integers(-6, 7, (dim, n)).astype(float) for n in ne]
    times = [rng.integers(0, 8) + np.cumsum(rng.integers(1, 3, n)).astype(float) for n in ne]
    for offset in (1.0, 2.0):   # side by side at exactly 1 and 2 apart, at the same times
        track = np.zeros((dim, 4))
        track[0], track[1] = np.arange(4.0), 10.0 * offset
        positions += [track, track + np.eye(dim)[:, 1:2] * offset]
        times += [np.arange(4.0)] * 2
    return positions, times


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("dim", (2, 3))
def test_the_sweep_finds_exactly_the_pairs_of_a_pair_by_pair_test(shape, dim):
    rng = np.random.default_rng(dim * 10 + len(shape))
    for trial in range(6):
        positions, times = _lattice_vehicles(rng, 9, dim)
        boxes = spatial.interval_boxes(positions, times)
        for reach, pad in ((1.0, 0.0), (2.0, 0.0), (3.0, 0.5), (0.0, 0.0)):
            got = spatial.pair_table(boxes, *spatial.close_pairs(boxes, reach, shape, 1.0, pad))
            np.testing.assert_array_equal(got, _brute_close(boxes, reach, shape, 1.0, pad))


def test_the_sweep_keeps_pairs_whose_windows_only_touch_and_drops_a_vehicle_with_itself():
    positions = [np.array([[0.0, 1.0]]), np.array([[0.0, 1.0]]), np.array([[0.0, 1.0, 2.0]])]
    times = [np.array([0.0, 1.0]), np.array([1.0, 2.0]), np.array([2.0 + 1e-9, 3.0, 4.0])]
    boxes = spatial.interval_boxes(positions, times)
    got = spatial.pair_table(boxes, *spatial.close_pairs(boxes, 1.0, "disk", 1.0))
    assert got.tolist() == [[0, 1, 0, 0]]
    got = spatial.pair_table(boxes, *spatial.close_pairs(boxes, 1.0, "disk", 1.0, time_pad=1e-9))
    assert got.tolist() == [[0, 1, 0, 0], [1, 2, 0, 0]]


def test_one_vehicle_and_no_pieces_give_no_pairs():
    for positions, times in (([np.zeros((2, 5))], [np.arange(5.0)]), ([np.zeros((2, 1))] * 3, [np.zeros(1)] * 3)):
        boxes = spatial.interval_boxes(positions, times)
        first, second = spatial.close_pairs(boxes, 5.0, "disk", 1.0)
        assert len(first) == len(second) == 0


def test_present_marks_the_rows_of_a_table_sorted_or_not():
    rng = np.random.default_rng(3)
    rows = np.unique(rng.integers(0, 6, (300, 4)), axis=0)
    table = np.concatenate([rows[rng.choice(len(rows), 40)], rng.integers(0, 9, (20, 4))])
    expected = rounds.contains(table, rows)
    np.testing.assert_array_equal(spatial.present(rows, table), expected)
    shuffled = rng.permutation(len(rows))
    np.testing.assert_array_equal(spatial.present(rows[shuffled], table), expected[shuffled])
    repeated = np.concatenate([rows, rows[:10]])
    np.testing.assert_array_equal(spatial.present(repeated, table), rounds.contains(table, repeated))
    assert not spatial.present(rows, np.zeros((0, 4))).any() and not len(spatial.present(np.zeros((0, 4)), table))


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("dim", (2, 3))
def test_near_interval_pairs_hold_every_row_within_the_reach_at_exact_distances(shape, dim):
    rng = np.random.default_rng(7 + dim)
    for trial in range(5):
        positions, times = _lattice_vehicles(rng, 12, dim)
        rows = certify.all_interval_pairs([p.shape[1] for p in positions])
        clearance = certify.segment_clearance(rows, positions, times, shape, 1.0)
        assert np.any(clearance == 1.0) and np.any(clearance == 2.0)
        for margin in (1.0, 2.0, 2.5):
            near = spatial.near_interval_pairs(positions, times, shape, 1.0, margin)
            kept = spatial.present(rows, near)
            assert np.all(kept[clearance < margin])
            assert np.all(clearance[~kept] >= margin)


def _crossing(n, seed, shape="disk", late=()):
    """Crossing traffic, with another zone shape, some vehicles starting long after the others."""
    raw = generators.crossing(n, seed=seed)
    raw["separation"]["shape"] = shape
    for index in late:
        raw["vehicles"][index]["start_time"] = 5000.0 * (1 + index)
    return parse(raw, "test", raw["name"])


def _jumpy(trajs, rng, size):
    """The trajectories with noise on their states: conflicts, near misses and far pairs at once."""
    return [replace(tr, X=tr.X + rng.normal(0.0, size, tr.X.shape)) for tr in trajs]


CROSSINGS = [(14, 1, "disk", ()), (14, 2, "box", ()), (10, 3, "disk", (0, 4, 5)), (1, 0, "disk", ())]


@pytest.mark.parametrize("n,seed,shape,late", CROSSINGS)
def test_certification_and_near_pairs_equal_the_all_pairs_ones(n, seed, shape, late):
    scenario = _crossing(n, seed, shape, late)
    rng = np.random.default_rng(seed)
    guesses = initial_guesses(scenario)
    skeleton = problem.build(scenario, pairs=np.zeros((0, 4)))
    if n == 1:
        assert skeleton.zone is None or not len(rounds.near_pairs(skeleton, guesses, np.inf))
        return
    for margin in (1.3, 2.0, 4.0):
        np.testing.assert_array_equal(rounds.near_pairs(skeleton, guesses, margin),
                                      allpairs.near_pairs(skeleton, guesses, margin))
    pairs = rounds.near_pairs(skeleton, guesses, 2.0)
    prob = problem.build(scenario, pairs=pairs)
    uncertified = 0
    for size in (0.0, 3.0, 15.0):
        trajs = _jumpy(guesses, rng, size)
        indexed, brute = rounds.certification(prob, trajs), allpairs.certification(prob, trajs)
        uncertified += brute.n_uncertified
        assert (indexed.in_nlp, indexed.proved, indexed.certified) == (brute.in_nlp, brute.proved, brute.certified)
        np.testing.assert_array_equal(indexed.uncertified, brute.uncertified)
        for margin in (1.3, 3.0, np.inf):
            np.testing.assert_array_equal(rounds.near_pairs(prob, trajs, margin),
                                          allpairs.near_pairs(prob, trajs, margin))
    assert uncertified or late   # the noise brings some left-out pairs into conflict


def test_certification_of_vehicles_that_never_meet_in_time_proves_them_all():
    scenario = _crossing(6, 4, late=(1, 2, 3, 4, 5))
    prob = problem.build(scenario, pairs=np.zeros((0, 4)))
    trajs = initial_guesses(scenario)
    every = certify.all_interval_pairs([v.ne for v in prob.vehicles])
    indexed, brute = rounds.certification(prob, trajs), allpairs.certification(prob, trajs)
    assert (indexed.in_nlp, indexed.proved, indexed.certified) == (brute.in_nlp, brute.proved, brute.certified) == (0, len(every), 0)
    assert not len(rounds.near_pairs(prob, trajs, np.inf)) and not len(indexed.uncertified)


def test_never_overlap_from_per_point_windows_equals_the_row_by_row_formula():
    rng = np.random.default_rng(9)
    ne = rng.integers(2, 9, 12)
    eval_s = [np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, n - 2)])) for n in ne]
    t0, t_min = rng.uniform(0, 40, 12), rng.uniform(4, 20, 12)
    t_max = t_min * rng.uniform(1.0, 3.0, 12)
    rows = certify.all_interval_pairs(ne)
    a, b, k, j = rows.T
    earliest_a, latest_a = t0[a] + _eval_s_at(eval_s, a, k) * t_min[a], t0[a] + _eval_s_at(eval_s, a, k + 1) * t_max[a]
    earliest_b, latest_b = t0[b] + _eval_s_at(eval_s, b, j) * t_min[b], t0[b] + _eval_s_at(eval_s, b, j + 1) * t_max[b]
    expected = (earliest_a > latest_b + 1e-6) | (earliest_b > latest_a + 1e-6)
    got = certify.never_overlap(rows, eval_s, t0, t_min, t_max)
    np.testing.assert_array_equal(got, expected)
    assert got.any() and not got.all()


@pytest.mark.parametrize("fixed", [(), (1,), (0, 3, 4, 11)])
def test_the_count_of_pairs_that_can_overlap_equals_the_pairs_never_overlap_leaves(fixed):
    rng = np.random.default_rng(10)
    ne = rng.integers(1, 9, 12)                     # a vehicle of one point has no interval
    eval_s = [np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, n - 2)]))[:n] for n in ne]
    t0, t_min = rng.uniform(0, 40, 12), rng.uniform(4, 20, 12)
    t_max = t_min * rng.uniform(1.0, 3.0, 12)
    t0[5] = t0[6] + eval_s[6][-1] * t_max[6] + 1e-6   # vehicle 5 starts where 6 ends, within the tolerance
    rows = certify.all_interval_pairs(ne)
    both_fixed = np.isin(rows[:, 0], fixed) & np.isin(rows[:, 1], fixed)
    expected = int((~certify.never_overlap(rows, eval_s, t0, t_min, t_max) & ~both_fixed).sum())
    assert 0 < expected < len(rows)
    assert certify.overlapping_count(eval_s, t0, t_min, t_max, fixed=fixed) == expected


def _eval_s_at(eval_s, vehicle, point):
    return np.array([eval_s[v][p] for v, p in zip(vehicle, point)])


def test_the_sweep_in_small_chunks_finds_the_same_pairs(monkeypatch):
    rng = np.random.default_rng(12)
    positions, times = _lattice_vehicles(rng, 10, 2)
    boxes = spatial.interval_boxes(positions, times)
    whole = spatial.pair_table(boxes, *spatial.close_pairs(boxes, 2.0, "disk", 1.0))
    monkeypatch.setattr(spatial, "PAIR_BUDGET", 7)
    np.testing.assert_array_equal(spatial.pair_table(boxes, *spatial.close_pairs(boxes, 2.0, "disk", 1.0)), whole)
    assert len(whole) > 7
