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


def test_pairs_of_whole_intervals_are_named_by_their_old_numbers_and_pieces_of_split_ones_by_minus_one():
    old = [np.linspace(0, 1, 4), np.linspace(0, 1, 3)]
    new = [np.array([0, 1 / 6, 1 / 3, 2 / 3, 0.8, 0.9, 1.0]), np.array([0, 0.25, 0.5, 1])]
    pairs = np.array([[0, 1, 1, 1], [0, 1, 0, 0], [0, 1, 2, 1]])
    # a1's interval 1 is whole (now 2), 0 and 2 are split; a2's interval 1 is whole (now 2), 0 split
    named = rounds.in_old_intervals(np.array([[0, 1, 2, 2], [0, 1, 0, 2], [0, 1, 2, 0], [0, 1, 4, 1]]), old, new)
    assert named.tolist() == [[0, 1, 1, 1], [0, 1, -1, 1], [0, 1, 1, -1], [0, 1, -1, -1]]
    assert len(rounds.in_old_intervals(rounds.remap_pairs(pairs, old, new), old, new)) == 1 + 4 + 3


def test_a_refined_round_keeps_the_duals_of_pairs_of_whole_intervals_and_starts_the_pieces_afresh():
    from types import SimpleNamespace

    from modelgen.scenarios import generators
    from modelgen.trajectory import problem
    from modelgen.trajectory.pipeline import initial_guesses

    sc = generators.build("crossing", n=3, seed=0)
    guesses = initial_guesses(sc)
    old = problem.build(sc)
    duals = old.model.variables["y_pairs"]
    solved = (np.arange(len(old.pairs))[:, None] + 1 + np.arange(duals.shape[1]) / 10)   # no start value looks so
    x_old = np.zeros(old.model.n_vars)
    x_old[duals.start:duals.start + duals.size] = solved.reshape(-1)
    old_s = old.eval_s
    new_s = [np.sort(np.append(old_s[0], 0.5 * (old_s[0][1] + old_s[0][2])))] + old_s[1:]   # split interval 1 of a1
    new = problem.build(sc, eval_s=new_s, pairs=rounds.remap_pairs(old.pairs, old_s, new_s))
    x_new = rounds.carry_over(old, SimpleNamespace(x_flat=x_old), new, guesses)
    carried = new.model.variables["y_pairs"]
    got = x_new[carried.start:carried.start + carried.size].reshape(carried.shape)
    fresh = problem.build(sc, eval_s=new_s, pairs=new.pairs)
    problem.initialise(fresh, guesses)
    afresh = fresh.model.variables["y_pairs"].init.reshape(carried.shape)
    named = rounds.in_old_intervals(new.pairs, old_s, new_s)
    keys = {tuple(r): k for k, r in enumerate(old.pairs)}
    whole = (named[:, 2:] >= 0).all(axis=1)
    assert whole.any() and (~whole).any()
    assert (whole & (new.pairs[:, 0] == 0) & (new.pairs[:, 2] > 1)).any()   # kept although its number shifted
    np.testing.assert_array_equal(got[whole], solved[[keys[tuple(r)] for r in named[whole]]])
    np.testing.assert_array_equal(got[~whole], afresh[~whole])
