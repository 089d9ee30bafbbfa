"""Bookkeeping of the rounds: interval pairs carried to a refined grid, and tables merged and looked up."""
import numpy as np

from modelgen.trajectory import refine, rounds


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


def _solved_point(prob):
    """A stand-in for a solve of ``prob``: distinct values everywhere, no start value looks so."""
    from types import SimpleNamespace

    n, m = prob.model.n_vars, prob.model.n_cons
    return SimpleNamespace(x_flat=1000.0 + np.arange(n), duals_flat=-1000.0 - np.arange(m),
                           lower_multipliers_flat=1.0 + np.arange(n) / n, upper_multipliers_flat=-1.0 - np.arange(n) / n)


def _split_first_vehicle(prob, interval):
    old_s = prob.eval_s
    s = old_s[0]
    return [np.sort(np.append(s, 0.5 * (s[interval] + s[interval + 1])))] + old_s[1:]


def _items(values, item):
    return values[item.start:item.start + item.size].reshape(item.shape)


def test_a_refined_round_keeps_the_duals_of_pairs_of_whole_intervals_and_starts_the_pieces_afresh():
    from modelgen.scenarios import generators
    from modelgen.trajectory import problem
    from modelgen.trajectory.pipeline import initial_guesses

    sc = generators.build("crossing", n=3, seed=0)
    guesses = initial_guesses(sc)
    old = problem.build(sc)
    solved = _solved_point(old)
    old_s, new_s = old.eval_s, _split_first_vehicle(old, 1)
    new = problem.build(sc, eval_s=new_s, pairs=rounds.remap_pairs(old.pairs, old_s, new_s))
    start = rounds.carry_over(old, solved, new, guesses)
    fresh = problem.build(sc, eval_s=new_s, pairs=new.pairs)
    problem.initialise(fresh, guesses, separating=True)
    named = rounds.in_old_intervals(new.pairs, old_s, new_s)
    keys = {tuple(r): k for k, r in enumerate(old.pairs)}
    whole = (named[:, 2:] >= 0).all(axis=1)
    assert whole.any() and (~whole).any()
    assert (whole & (new.pairs[:, 0] == 0) & (new.pairs[:, 2] > 1)).any()   # kept although its number shifted
    kept = [keys[tuple(r)] for r in named[whole]]
    got = _items(start.x_flat, new.model.variables["y_pairs"])
    np.testing.assert_array_equal(got[whole], _items(solved.x_flat, old.model.variables["y_pairs"])[kept])
    np.testing.assert_array_equal(got[~whole], fresh.model.variables["y_pairs"].init[~whole])
    for name in ("pairs_c00", "pairs_c11"):
        duals = _items(start.duals_flat, new.model.constraints[name])
        np.testing.assert_array_equal(duals[whole], _items(solved.duals_flat, old.model.constraints[name])[kept])
        assert np.isnan(duals[~whole]).all()


def test_a_refined_round_keeps_every_old_evaluation_points_rows_and_the_items_no_refinement_reshapes():
    from modelgen.scenarios import generators
    from modelgen.trajectory import problem
    from modelgen.trajectory.pipeline import initial_guesses

    sc = generators.build("crossing", n=3, seed=0)
    guesses = initial_guesses(sc)
    old = problem.build(sc)
    solved = _solved_point(old)
    new_s = _split_first_vehicle(old, 2)
    new = problem.build(sc, eval_s=new_s, pairs=rounds.remap_pairs(old.pairs, old.eval_s, new_s))
    start = rounds.carry_over(old, solved, new, guesses)
    at = refine.point_map(old.eval_s[0], new_s[0])                        # a1's old points, now
    added = np.setdiff1d(np.arange(len(new_s[0])), at)
    assert new.point_rows and set(new.point_rows) == set(old.point_rows)
    for name, owner in new.point_rows.items():
        got = _items(start.duals_flat, new.model.constraints[name])
        was = _items(solved.duals_flat, old.model.constraints[name])
        first = np.flatnonzero(owner == 0)
        np.testing.assert_array_equal(got[first[at]], was[np.flatnonzero(old.point_rows[name] == 0)])
        assert np.isnan(got[first[added]]).all()
        others = owner != 0
        np.testing.assert_array_equal(got[others], was[old.point_rows[name] != 0])
    positions = new.vehicles[0].R
    np.testing.assert_array_equal(_items(start.x_flat, positions)[:, at], _items(solved.x_flat, old.vehicles[0].R))
    for name in ("T", "x_a1", "u_a2"):
        for carried, source in ((start.x_flat, solved.x_flat), (start.lower_flat, solved.lower_multipliers_flat),
                                (start.upper_flat, solved.upper_multipliers_flat)):
            np.testing.assert_array_equal(_items(carried, new.model.variables[name]),
                                          _items(source, old.model.variables[name]))
    dynamics = next(name for name in new.model.constraints if name.startswith("dyn_"))
    np.testing.assert_array_equal(_items(start.duals_flat, new.model.constraints[dynamics]),
                                  _items(solved.duals_flat, old.model.constraints[dynamics]))


def test_a_refined_round_keeps_the_obstacle_rows_of_whole_intervals_only():
    from modelgen.trajectory import problem
    from modelgen.trajectory.pipeline import initial_guesses
    from modelgen.trajectory.scenario import load

    sc = load("fig3_obstacles")
    guesses = initial_guesses(sc)
    old = problem.build(sc)
    solved = _solved_point(old)
    new_s = _split_first_vehicle(old, 4)
    new = problem.build(sc, eval_s=new_s)
    start = rounds.carry_over(old, solved, new, guesses)
    pieces = refine.interval_map(old.eval_s[0], new_s[0])
    whole = np.array([p[0] if len(p) == 1 else -1 for p in pieces])
    assert (whole == -1).sum() == 1 and len(pieces[4]) == 2 and new.interval_rows
    for name in new.interval_rows:
        is_family = name in new.model.constraints
        values, source = (start.duals_flat, solved.duals_flat) if is_family else (start.x_flat, solved.x_flat)
        items_new, items_old = ((new.model.constraints, old.model.constraints) if is_family
                                else (new.model.variables, old.model.variables))
        got, was = _items(values, items_new[name]), _items(source, items_old[name])
        np.testing.assert_array_equal(got[whole[whole >= 0]], was[whole >= 0])
        assert not np.isin(got[pieces[4]], was).any()
