"""Bookkeeping of the rounds: interval pairs carried to a refined grid, and tables merged and looked up."""
import numpy as np

from modelgen.trajectory import rounds


def test_refined_intervals_carry_every_old_pair_to_all_their_pieces():
    old = [np.linspace(0, 1, 4), np.linspace(0, 1, 3)]
    new = [np.array([0, 1 / 6, 1 / 3, 2 / 3, 0.8, 0.9, 1.0]), np.array([0, 0.25, 0.5, 1])]
    pairs = np.array([[0, 1, 0, 0], [0, 1, 2, 1]])
    carried = rounds.remap_pairs(pairs, old, new)
    expected = {(0, 1, k, j) for k in (0, 1) for j in (0, 1)} | {(0, 1, k, 2) for k in (3, 4, 5)}
    assert {tuple(r) for r in carried} == expected


def test_an_unrefined_grid_keeps_the_pairs_as_they_are():
    s = [np.linspace(0, 1, 5)] * 3
    pairs = np.array([[0, 1, 3, 0], [1, 2, 0, 2], [0, 2, 1, 1]])
    np.testing.assert_array_equal(rounds.remap_pairs(pairs, s, s), np.unique(pairs, axis=0))


def test_tables_merge_without_repeats_and_membership_is_exact():
    table = np.array([[0, 1, 2, 3], [0, 2, 0, 0]])
    rows = np.array([[0, 1, 2, 3], [1, 2, 0, 0], [0, 1, 3, 2]])
    assert rounds.contains(table, rows).tolist() == [True, False, False]
    assert len(rounds.merge(table, rows)) == 4
