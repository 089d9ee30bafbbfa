"""Refinement of evaluation points where the polynomials fall short, and the old-to-new interval map."""
import numpy as np
import pytest

from modelgen.trajectory import checks, refine
from test_checks import SEPARATION, bumped_pair

UNIFORM = np.linspace(0.0, 1.0, 7)


def _intervals_changed(old, new):
    return [k for k, pieces in enumerate(refine.interval_map(old, new)) if len(pieces) > 1]


def test_only_intervals_with_violations_are_split():
    a, b = bumped_pair()
    violations = {"a": [3.0, 11.9], "b": []}  # a: s = 0.25 (interval 1) and s = 0.992 (interval 5)
    new_a, new_b = refine.refine_eval_points([UNIFORM, UNIFORM], [a, b], violations)
    assert _intervals_changed(UNIFORM, new_a) == [1, 5]
    np.testing.assert_array_equal(new_b, UNIFORM)
    assert np.isin(UNIFORM, new_a).all() and new_a[0] == 0.0 and new_a[-1] == 1.0
    assert np.all(np.diff(new_a) > 0)
    assert 0.25 in new_a  # central violation: split where it is
    assert np.isclose(new_a, (5 / 6 + 1) / 2).any()  # near the end of its interval: the midpoint instead
    assert len(new_a) == len(UNIFORM) + 2


def test_split_points_choose_the_violation_or_the_midpoint():
    np.testing.assert_allclose(refine.split_points(0.0, 1.0, np.array([0.4])), [0.4])
    np.testing.assert_allclose(refine.split_points(0.0, 1.0, np.array([0.05])), [0.5])  # no sliver at the end
    np.testing.assert_allclose(refine.split_points(0.0, 1.0, np.array([0.3, 0.7])), [0.3, 0.7])
    np.testing.assert_allclose(refine.split_points(0.0, 1.0, np.array([0.3, 0.32, 0.99])), [0.3, 0.5])
    np.testing.assert_allclose(refine.split_points(0.0, 0.0026, np.array([0.0007])), [0.0013])  # fallback
    assert len(refine.split_points(0.0, 1.0, np.array([0.5, 0.5, 0.5]))) == 1


def test_no_interval_becomes_shorter_than_the_minimum_spacing():
    eval_s = np.array([0.0, 0.0015, 0.0045, 0.5, 1.0])
    a, _ = bumped_pair()
    times = a.t0 + a.T * np.array([0.0003, 0.0014, 0.0030, 0.0044, 0.26, 0.27, 0.28])
    (new,) = refine.refine_eval_points([eval_s], [a], {"a": times.tolist()})
    assert np.diff(new).min() >= 1e-3 - 1e-15
    assert _intervals_changed(eval_s, new) == [1, 2]  # the 0.0015-long interval cannot be split
    (coarse,) = refine.refine_eval_points([eval_s], [a], {"a": times.tolist()}, min_spacing=0.01)
    assert _intervals_changed(eval_s, coarse) == [2]
    assert np.diff(coarse)[2:].min() >= 0.01


def test_refinement_of_a_polynomial_dip_exposes_it_to_the_straight_segments():
    a, b = bumped_pair()
    violations = checks.polynomial_violations([a, b], SEPARATION)
    new = refine.refine_eval_points([a.eval_fractions, b.eval_fractions], [a, b], violations)
    assert _intervals_changed(a.eval_fractions, new[0]) == [1]
    assert _intervals_changed(b.eval_fractions, new[1]) == [0]
    assert checks.separation([a, b], SEPARATION)["min_ratio"] >= 1.0
    a.eval_s, b.eval_s = new
    # an evaluation point now sits at the dip, where the NLP's constraints will see it
    assert checks.separation([a, b], SEPARATION)["min_ratio"] < 0.9


def test_interval_map_is_consistent():
    old = np.array([0.0, 0.2, 0.5, 1.0])
    new = np.array([0.0, 0.1, 0.15, 0.2, 0.5, 0.75, 1.0])
    mapping = refine.interval_map(old, new)
    assert [m.tolist() for m in mapping] == [[0, 1, 2], [3], [4, 5]]
    np.testing.assert_array_equal(np.concatenate(mapping), np.arange(len(new) - 1))
    for k, pieces in enumerate(mapping):
        assert new[pieces[0]] == old[k] and new[pieces[-1] + 1] == old[k + 1]
    a, b = bumped_pair()
    refined = refine.refine_eval_points([UNIFORM], [a], {"a": [0.5, 3.0, 7.0]})[0]
    mapping = refine.interval_map(UNIFORM, refined)
    np.testing.assert_array_equal(np.concatenate(mapping), np.arange(len(refined) - 1))
    with pytest.raises(ValueError, match="contain every old"):
        refine.interval_map(old, np.array([0.0, 0.1, 0.5, 1.0]))


def test_bad_evaluation_points_are_refused():
    a, _ = bumped_pair()
    for bad in ([0.1, 0.5, 1.0], [0.0, 0.5, 0.9], [0.0, 0.6, 0.4, 1.0], [0.0, 0.5, 0.5, 1.0]):
        with pytest.raises(ValueError, match="increase from 0 to 1"):
            refine.refine_eval_points([np.array(bad)], [a], {"a": []})
    with pytest.raises(ValueError, match="2 sets of evaluation points for 1 vehicles"):
        refine.refine_eval_points([UNIFORM, UNIFORM], [a], {})
