"""Certificates for interval pairs outside the NLP: hand-made geometry, soundness, exactness, clearance."""
from itertools import combinations, product

import numpy as np
import pytest
from scipy.optimize import linprog

from modelgen.trajectory import avoidance
from modelgen.trajectory import certify as certify_module
from modelgen.trajectory.certify import (SHAPES, Kind, all_interval_pairs, best_duals, certify, corner_minimum,
                                         never_overlap, segment_clearance)

MARGIN = 1e-6
CASES = list(product((2, 3), SHAPES))


def _embed(xs, dim, y=0.0):
    """Points with the given x coordinates, ``y`` as second coordinate and zeros after: ``(dim, n)``."""
    xs = np.asarray(xs, dtype=float)
    out = np.zeros((dim, len(xs)))
    out[0], out[1] = xs, y
    return out


def _corners(pairs, positions, times):
    """Independent corner computation: ``(M, 4, dim + 1)`` for p in (k, k+1), q in (j, j+1)."""
    z = []
    for a, b, k, j in pairs:
        z.append([np.append(positions[a][:, p] - positions[b][:, q], times[a][p] - times[b][q])
                  for p in (k, k + 1) for q in (j, j + 1)])
    return np.array(z)


def _gauge(x, shape):
    return np.linalg.norm(x, axis=-1) if shape == "disk" else np.abs(x).max(axis=-1)


def _relative_at(row, positions, times, t):
    """``r_a(t) − r_b(t)`` on the two straight segments of an interval pair, ``(len(t), dim)``."""
    a, b, k, j = row
    out = []
    for vehicle, index in ((a, k), (b, j)):
        t0, t1 = times[vehicle][index], times[vehicle][index + 1]
        r0, r1 = positions[vehicle][:, index], positions[vehicle][:, index + 1]
        out.append(r0 + ((t - t0) / (t1 - t0))[:, None] * (r1 - r0))
    return out[0] - out[1]


def _window(row, times):
    a, b, k, j = row
    return max(times[a][k], times[b][j]), min(times[a][k + 1], times[b][j + 1])


def _random_encounter(rng, dim, rows, vehicles=30, spread=3.0):
    """Jumpy random trajectories with non-uniform times and different ``ne``; rows with nearby times.

    Choosing ``j`` near ``k`` makes most time windows overlap, so all three methods and plenty of
    conflicts occur.
    """
    ne = rng.integers(5, 12, vehicles)
    positions = [rng.uniform(-spread, spread, (dim, n)) for n in ne]
    times = [rng.uniform(0, 1) + np.cumsum(rng.uniform(0.5, 1.5, n)) for n in ne]
    a = rng.integers(0, vehicles - 1, rows)
    b = rng.integers(a + 1, vehicles)
    k = (rng.uniform(size=rows) * (ne[a] - 1)).astype(int)
    j = np.clip(k + rng.integers(-1, 2, rows), 0, ne[b] - 2)
    return np.column_stack([a, b, k, j]), positions, times


def _check_certificates(found, pairs, positions, times, shape, distance):
    """Every certificate satisfies the Theorem's premises, checked from scratch."""
    z = _corners(pairs, positions, times)
    dim = z.shape[2] - 1
    y = found.y
    assert found.certified.dtype == bool and y.shape == (len(pairs), dim + 1)
    assert np.array_equal(found.certified, found.kind != Kind.NONE)
    assert np.all(np.isnan(y[~found.certified]))
    good = y[found.certified]
    values = np.einsum("mcd,md->mc", z[found.certified], good)
    assert np.all(values >= 1.0 + MARGIN)
    spatial = good[:, :dim]
    polar = np.linalg.norm(spatial, axis=1) if shape == "disk" else np.abs(spatial).sum(axis=1)
    assert np.all(distance * polar <= 1.0)
    assert np.all(y[found.kind == Kind.TIME, :dim] == 0.0)
    assert np.all(y[found.kind == Kind.SPACE, dim] == 0.0)


def test_all_interval_pairs_lists_every_pair_in_order():
    ne = [3, 1, 4, 2]
    expected = [(a, b, k, j) for a, b in combinations(range(len(ne)), 2)
                for k in range(ne[a] - 1) for j in range(ne[b] - 1)]
    got = all_interval_pairs(ne)
    assert got.dtype == np.int64 and got.shape == (len(expected), 4)
    assert [tuple(r) for r in got] == expected
    assert all_interval_pairs([5]).shape == (0, 4)


def test_never_overlap_is_a_proof_for_any_admissible_durations():
    rng = np.random.default_rng(4)
    ne = [6, 9, 4]
    eval_s = [np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, n - 2)])) for n in ne]
    t0, t_min = rng.uniform(0, 5, 3), rng.uniform(4, 8, 3)
    t_max = t_min * rng.uniform(1.0, 2.0, 3)
    every = all_interval_pairs(ne)
    proved = never_overlap(every, eval_s, t0, t_min, t_max, eps=0.0)
    assert proved.any() and not proved.all()
    # the margin: windows 0.5·eps apart are not a proof, 2·eps apart are
    one = ([np.array([0.0, 1.0])] * 2, np.array([1.0, 1.0]))
    for gap, expected in ((0.5e-6, False), (2e-6, True)):
        assert never_overlap(all_interval_pairs([2, 2]), one[0], np.array([0.0, 1.0 + gap]), one[1], one[1],
                             eps=1e-6)[0] == expected
    for _ in range(200):
        duration = rng.uniform(t_min, t_max)
        times = [t0[v] + eval_s[v] * duration[v] for v in range(3)]
        start = np.array([max(times[a][k], times[b][j]) for a, b, k, j in every])
        end = np.array([min(times[a][k + 1], times[b][j + 1]) for a, b, k, j in every])
        assert np.all(start[proved] > end[proved])


@pytest.mark.parametrize("dim,shape", CASES)
def test_far_apart_in_space_at_the_same_time_is_a_space_certificate(dim, shape):
    positions = [_embed([0, 4], dim, y=2.0), _embed([0, 4], dim, y=-2.0)]  # side by side, 4 apart
    times = [np.array([0.0, 1.0]), np.array([0.0, 1.0])]
    found = certify(all_interval_pairs([2, 2]), positions, times, shape, 1.0)
    assert found.kind[0] == Kind.SPACE
    _check_certificates(found, all_interval_pairs([2, 2]), positions, times, shape, 1.0)
    np.testing.assert_allclose(segment_clearance(all_interval_pairs([2, 2]), positions, times, shape, 1.0), 4.0)


@pytest.mark.parametrize("dim,shape", CASES)
def test_same_place_at_different_times_is_a_time_certificate(dim, shape):
    positions = [_embed([0, 0], dim), _embed([0, 0], dim)]
    times = [np.array([0.0, 1.0]), np.array([1.5, 3.0])]
    pairs = all_interval_pairs([2, 2])
    found = certify(pairs, positions, times, shape, 1.0)
    assert found.kind[0] == Kind.TIME
    _check_certificates(found, pairs, positions, times, shape, 1.0)
    assert segment_clearance(pairs, positions, times, shape, 1.0)[0] == np.inf


@pytest.mark.parametrize("dim,shape", CASES)
def test_crossing_segments_are_not_certified(dim, shape):
    along_x = _embed([-5, 5], dim)
    along_y = np.zeros((dim, 2))
    along_y[1] = [-5, 5]
    positions, times = [along_x, along_y], [np.array([0.0, 1.0]), np.array([0.1, 1.1])]
    pairs = all_interval_pairs([2, 2])
    assert not certify(pairs, positions, times, shape, 1.0).certified[0]
    assert segment_clearance(pairs, positions, times, shape, 1.0)[0] < 1.0


@pytest.mark.parametrize("dim,shape", CASES)
def test_touching_at_exactly_the_distance_is_not_certified_with_a_margin(dim, shape):
    positions = [_embed([0, 4], dim, y=0.5), _embed([0, 4], dim, y=-0.5)]  # exactly d = 1 apart
    times = [np.array([0.0, 1.0]), np.array([0.0, 1.0])]
    pairs = all_interval_pairs([2, 2])
    assert not certify(pairs, positions, times, shape, 1.0).certified[0]
    assert certify(pairs, positions, times, shape, 0.999).certified[0]
    np.testing.assert_allclose(segment_clearance(pairs, positions, times, shape, 1.0), 1.0)


@pytest.mark.parametrize("dim,shape", CASES)
def test_a_tilted_space_time_hyperplane_certifies_what_time_and_space_cannot(dim, shape):
    # a sweeps x = 0 → 10 during [0, 1]; b waits at x = 5 during [0.9, 1.9]. The spatial corners
    # (−5, −5, 5, 5) straddle the origin and the time corners (−0.9, −1.9, 0.1, −0.9) change sign,
    # but while both exist (t ∈ [0.9, 1]) a is 4 to 5 ahead of b.
    positions = [_embed([0, 10], dim), _embed([5, 5], dim)]
    times = [np.array([0.0, 1.0]), np.array([0.9, 1.9])]
    pairs = all_interval_pairs([2, 2])
    z = _corners(pairs, positions, times)[0]
    assert z[:, 0].min() < 0 < z[:, 0].max() and z[:, -1].min() < 0 < z[:, -1].max()
    found = certify(pairs, positions, times, shape, 1.0)
    assert found.kind[0] == Kind.MIXED
    _check_certificates(found, pairs, positions, times, shape, 1.0)
    assert np.min(z @ found.y[0]) >= 4.0 * (1 - 1e-9)  # the best certificate: the gap of 4 at Δt = 0
    np.testing.assert_allclose(segment_clearance(pairs, positions, times, shape, 1.0), 4.0)
    assert not certify(pairs, positions, times, shape, 4.01).certified[0]


@pytest.mark.parametrize("dim,shape", CASES)
def test_windows_that_only_touch_need_the_corner_with_no_time_gap(dim, shape):
    # a reaches x = 10 at t = 1, the instant b appears at x = 5: one common time, 5 apart. The time
    # gaps (−1, −2, 0, −1) include a zero, so only the slice through that corner certifies it.
    positions = [_embed([0, 10], dim), _embed([5, 5], dim)]
    times = [np.array([0.0, 1.0]), np.array([1.0, 2.0])]
    pairs = all_interval_pairs([2, 2])
    found = certify(pairs, positions, times, shape, 1.0)
    assert found.kind[0] == Kind.MIXED
    _check_certificates(found, pairs, positions, times, shape, 1.0)
    assert np.min(_corners(pairs, positions, times)[0] @ found.y[0]) >= 5.0 * (1 - 1e-9)
    np.testing.assert_allclose(segment_clearance(pairs, positions, times, shape, 1.0), 5.0)


@pytest.mark.parametrize("shape", SHAPES)
def test_crossing_one_above_the_other_is_separated_by_the_face_of_the_corner_hull(shape):
    # a crosses along x at height 2 while b crosses along y: the spatial corners are the rectangle
    # x ∈ [−1.5, 0.5], y ∈ [−0.7, 1.3] at z = 2, whose nearest point to the origin, (0, 0, 2), is
    # inside it (on no edge or diagonal); only the vertical direction certifies it as space-only
    positions = [np.array([[-1.0, 1.0], [0.3, 0.3], [2.0, 2.0]]), np.array([[0.5, 0.5], [-1.0, 1.0], [0.0, 0.0]])]
    times = [np.array([0.0, 1.0]), np.array([0.0, 1.0])]
    pairs = all_interval_pairs([2, 2])
    found = certify(pairs, positions, times, shape, 1.6)
    assert found.kind[0] == Kind.SPACE
    _check_certificates(found, pairs, positions, times, shape, 1.6)
    np.testing.assert_allclose(found.y[0, :3] * 1.6, [0.0, 0.0, 1.0], atol=1e-9)
    assert not certify(pairs, positions, times, shape, 2.01).certified[0]


def test_a_tilted_parallelogram_beyond_a_box_corner_is_separated_by_its_own_plane():
    # the spatial corners c ± u ± v lie in the plane x + y + z = 3.3, just beyond the box's corner
    # (1, 1, 1); every coordinate range straddles 0, and only the plane's normal separates them
    centre, u, v = np.full(3, 1.1), np.array([2.0, -2.0, 0.0]), np.array([2.0, 2.0, -4.0])
    positions = [np.column_stack([centre - u, centre + u]), np.column_stack([v, -v])]
    times = [np.array([0.0, 1.0]), np.array([0.0, 1.0])]
    pairs = all_interval_pairs([2, 2])
    z = _corners(pairs, positions, times)[0]
    assert np.all(z[:, :3].min(axis=0) < 0) and np.all(z[:, :3].max(axis=0) > 0)
    found = certify(pairs, positions, times, "box", 1.0)
    assert found.kind[0] == Kind.SPACE
    _check_certificates(found, pairs, positions, times, "box", 1.0)
    np.testing.assert_allclose(found.y[0, :3], np.full(3, 1 / 3), rtol=1e-9)
    assert not certify(pairs, positions, times, "box", 1.11).certified[0]


def test_a_wrong_candidate_is_never_returned(monkeypatch):
    # replace the mixed method by one that claims a huge value for a useless dual: verification drops it
    def boastful(offset, slope):
        return np.full(offset.shape[1], 1e-3), np.full(offset.shape[1], np.inf)

    monkeypatch.setattr(certify_module, "_best_time_dual", boastful)
    rng = np.random.default_rng(5)
    for dim, shape in CASES:
        pairs, positions, times = _random_encounter(rng, dim, 500)
        found = certify(pairs, positions, times, shape, 1.0)
        _check_certificates(found, pairs, positions, times, shape, 1.0)
        assert found.counts()["mixed"] < 50


@pytest.mark.parametrize("dim,shape", CASES)
def test_random_certificates_are_valid_and_never_cover_a_conflict(dim, shape):
    rng = np.random.default_rng(10 * dim + len(shape))
    pairs, positions, times = _random_encounter(rng, dim, 4000)
    found = certify(pairs, positions, times, shape, 1.0)
    counts = found.counts()
    assert all(counts[k.name.lower()] > 100 for k in Kind), counts
    _check_certificates(found, pairs, positions, times, shape, 1.0)
    clearance = segment_clearance(pairs, positions, times, shape, 1.0)
    sampled = np.full(len(pairs), np.inf)
    for m, row in enumerate(pairs):
        start, end = _window(row, times)
        if start <= end:
            sampled[m] = _gauge(_relative_at(row, positions, times, np.linspace(start, end, 201)), shape).min()
    conflicting = sampled < 1.0
    assert conflicting.sum() > 100
    assert not np.any(found.certified & conflicting)
    # the Theorem: a certificate with margin keeps the straight segments at least that far apart;
    # and conversely (the corners' hull is the swept parallelogram) clearance with margin has one
    assert np.all(clearance[found.certified] >= 1.0 + MARGIN - 1e-12)
    assert np.all(found.certified[clearance >= (1.0 + MARGIN) * (1 + 1e-9)])


@pytest.mark.parametrize("dim,shape", CASES)
def test_best_duals_separate_every_row_a_certificate_covers(dim, shape):
    """The best dual lies in the polar set and under the time bound, its value is its smallest
    corner value, and it separates (value ≥ 1) every row with a certificate, conflicts never."""
    rng = np.random.default_rng(40 * dim + len(shape))
    pairs, positions, times = _random_encounter(rng, dim, 3000)
    z = _corners(pairs, positions, times)
    common = np.array([start <= end for start, end in (_window(row, times) for row in pairs)])
    for bound in (np.inf, 0.3):
        y, value = best_duals(pairs, positions, times, shape, 1.0, bound)
        assert np.array_equal(np.isfinite(value), common) and np.isfinite(y[common]).all()
        y, value, rows = y[common], value[common], z[common]
        polar = np.linalg.norm(y[:, :dim], axis=1) if shape == "disk" else np.abs(y[:, :dim]).sum(axis=1)
        assert np.all(polar <= 1.0 + 1e-12) and np.all(np.abs(y[:, dim]) <= bound)
        np.testing.assert_allclose(value, np.einsum("mcd,md->mc", rows, y).min(axis=1), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(value, corner_minimum(pairs[common], positions, times, y), rtol=1e-12, atol=1e-12)
    y, value = best_duals(pairs, positions, times, shape, 1.0)
    found = certify(pairs, positions, times, shape, 1.0)
    separated = found.certified & common
    assert separated.sum() > 100 and np.all(value[separated] >= 1.0)
    certificate = corner_minimum(pairs[separated], positions, times, found.y[separated])
    assert np.all(value[separated] >= certificate - 1e-12)     # no worse than the certificate's own dual
    conflicting = common & (segment_clearance(pairs, positions, times, shape, 1.0) < 1.0)
    assert conflicting.sum() > 50 and np.all(value[conflicting] < 1.0)


def _golden_minimum(f, low, high, iterations=120):
    """Minimum of a convex function of one variable on ``[low, high]`` by golden-section search."""
    inverse = (np.sqrt(5) - 1) / 2
    left, right = high - inverse * (high - low), low + inverse * (high - low)
    f_left, f_right = f(left), f(right)
    for _ in range(iterations):
        if f_left <= f_right:
            high, right, f_right = right, left, f_left
            left = high - inverse * (high - low)
            f_left = f(left)
        else:
            low, left, f_left = left, right, f_right
            right = low + inverse * (high - low)
            f_right = f(right)
    return min(f_left, f_right)


def _lp_bounds(z, shape, distance):
    """Bounds on the best certificate ``max_y min_c y·z_c`` (``y_s ∈ A°``) from an independent LP.

    The LP maximises ``τ ≤ 1000`` subject to ``y·z_c ≥ τ`` over a polytope containing ``A°`` (exactly
    ``A°`` for the box; for the disk the polygon or polytope of tangent planes of the polar ball),
    so its value is an upper bound; its ``y`` shrunk into ``A°`` gives the lower bound.
    """
    dim = z.shape[1] - 1
    if shape == "box":
        normals = np.array(list(product((-1.0, 1.0), repeat=dim)))
    elif dim == 2:
        angle = 2 * np.pi * np.arange(256) / 256
        normals = np.column_stack([np.cos(angle), np.sin(angle)])
    else:
        turn = np.pi * (3 - np.sqrt(5)) * np.arange(2000)
        height = 1 - 2 * (np.arange(2000) + 0.5) / 2000
        ring = np.sqrt(1 - height**2)
        normals = np.column_stack([ring * np.cos(turn), ring * np.sin(turn), height])
    rows = np.vstack([np.hstack([-z, np.ones((4, 1))]), np.hstack([normals * distance, np.zeros((len(normals), 2))])])
    res = linprog(np.append(np.zeros(dim + 1), -1.0), A_ub=rows, b_ub=np.append(np.zeros(4), np.ones(len(normals))),
                  bounds=[(None, None)] * (dim + 1) + [(None, 1000.0)], method="highs")
    assert res.status == 0
    spatial = res.x[:dim]
    polar = distance * (np.linalg.norm(spatial) if shape == "disk" else np.abs(spatial).sum())
    y = res.x[: dim + 1] / max(1.0, polar)
    return float(np.min(z @ y)), -res.fun


@pytest.mark.parametrize("dim,shape", CASES)
def test_certify_is_exact_against_an_independent_lp(dim, shape):
    rng = np.random.default_rng(20 * dim + len(shape))
    pairs, positions, times = _random_encounter(rng, dim, 3000)
    z = _corners(pairs, positions, times)
    hard = np.flatnonzero(~(np.all(z[:, :, -1] > 0, axis=1) | np.all(z[:, :, -1] < 0, axis=1)))[:150]
    outcomes = {"certified": 0, "not": 0, "space": 0, "not space": 0}
    for row in hard:
        lower, upper = _lp_bounds(z[row], shape, 1.0)
        # both bounds scale as 1/d: put each row's best certificate within 3 % of the threshold
        d = upper * rng.uniform(0.97, 1.03) if 0.05 < upper < 999 else 1.0
        found = certify(pairs[row:row + 1], positions, times, shape, d)
        if lower / d >= 1 + MARGIN + 1e-6:
            assert found.certified[0]
        if found.certified[0]:
            assert upper / d >= 1 + MARGIN - 1e-7
        outcomes["certified" if found.certified[0] else "not"] += 1
        # the space-only method is exact too: the same LP without the time column (y_t = 0)
        lower, upper = _lp_bounds(z[row] * np.append(np.ones(dim), 0.0), shape, 1.0)
        d = upper * rng.uniform(0.97, 1.03) if 0.05 < upper < 999 else 1.0
        found = certify(pairs[row:row + 1], positions, times, shape, d)
        if lower / d >= 1 + MARGIN + 1e-6:
            assert found.kind[0] == Kind.SPACE
        if found.kind[0] == Kind.SPACE:
            assert upper / d >= 1 + MARGIN - 1e-7
        outcomes["space" if found.kind[0] == Kind.SPACE else "not space"] += 1
    assert min(outcomes.values()) > 20, outcomes


@pytest.mark.parametrize("dim,shape", CASES)
def test_segment_clearance_is_the_minimum_over_the_common_window(dim, shape):
    rng = np.random.default_rng(30 * dim + len(shape))
    pairs, positions, times = _random_encounter(rng, dim, 400)
    clearance = segment_clearance(pairs, positions, times, shape, 0.7)
    overlapping = 0
    for row, value in zip(pairs, clearance):
        start, end = _window(row, times)
        if start > end:
            assert value == np.inf
            continue
        overlapping += 1
        t = np.linspace(start, end, 2001)
        ratio = _gauge(_relative_at(row, positions, times, t), shape) / 0.7
        assert value <= ratio.min() + 1e-12
        best = np.argmin(ratio)
        low, high = t[max(best - 1, 0)], t[min(best + 1, len(t) - 1)]
        refined = _golden_minimum(lambda s: _gauge(_relative_at(row, positions, times, np.array([s])), shape)[0],
                                  low, high)
        best_value = min(ratio.min(), refined / 0.7)
        np.testing.assert_allclose(value, best_value, rtol=1e-6, atol=1e-12)
    assert overlapping > 150


def test_empty_input_and_unknown_shape():
    positions, times = [np.zeros((2, 3)), np.ones((2, 3))], [np.arange(3.0), np.arange(3.0)]
    empty = np.zeros((0, 4), dtype=np.int64)
    found = certify(empty, positions, times, "disk", 1.0)
    assert found.certified.shape == (0,) and found.y.shape == (0, 3)
    assert segment_clearance(empty, positions, times, "box", 1.0).shape == (0,)
    y, value = best_duals(empty, positions, times, "disk", 1.0)
    assert y.shape == (0, 3) and value.shape == (0,)
    assert corner_minimum(empty, positions, times, y).shape == (0,)
    with pytest.raises(ValueError):
        certify(all_interval_pairs([3, 3]), positions, times, "sphere", 1.0)
    with pytest.raises(ValueError):
        best_duals(all_interval_pairs([3, 3]), positions, times, "sphere", 1.0)
