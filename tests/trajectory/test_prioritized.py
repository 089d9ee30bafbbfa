"""Prioritized planning: each vehicle in turn avoids the planned trajectories of those before it."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from modelgen.errors import ModelgenError, SolverNotFoundError
from modelgen.solvers import find_solver
from modelgen.trajectory import SolveOptions, pipeline, problem, solve_scenario
from modelgen.trajectory import scenario as schema

try:
    find_solver()
except SolverNotFoundError:
    pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)", allow_module_level=True)


def test_fixed_vehicles_have_no_constraints_of_their_own_and_only_pairs_with_a_free_one():
    sc = schema.load("table1_case3")
    free = problem.build(sc, fixed=frozenset())
    fixed = problem.build(sc, fixed=frozenset({0, 1, 2}))
    assert len(fixed.model.constraints) < len(free.model.constraints)
    rows = [sum(family.size for name, family in prob.model.constraints.items() if name.startswith("dyn_"))
            for prob in (free, fixed)]
    assert rows[1] * 4 == rows[0]   # the collocation rows of the free vehicle only (4 states x 10 slots)
    assert set(np.unique(fixed.pairs[:, 1])) == {3} and len(fixed.pairs) < len(free.pairs)
    problem.initialise(fixed, pipeline.initial_guesses(sc))
    problem.fix_vehicles(fixed)
    assert fixed.vehicles[0].X.fixed.all() and not fixed.vehicles[3].X.fixed.any()
    assert list(np.asarray(fixed.T.fixed)) == [True, True, True, False]


def test_each_vehicle_avoids_the_ones_before_it_and_keeps_their_plans(tmp_path):
    outcome = solve_scenario("table1_case2", SolveOptions(out_dir=tmp_path, planner="prioritized"))
    written = json.loads((tmp_path / "results.json").read_text())
    assert outcome.status == "solved" and written["planner"] == "prioritized"
    assert outcome.checks["separation"]["min_ratio"] >= 1 - 1e-6
    assert outcome.checks["separation"]["min_ratio_poly"] >= 0.99 and outcome.pairs_uncertified == 0
    turns = {}
    for record in written["rounds"]:
        turns.setdefault(record["vehicle"], []).append(record)
    assert list(turns) == ["a1", "a2", "a3"]
    assert turns["a1"][0]["avoided"] == 0 and turns["a1"][0]["pairs_in_nlp"] == 0
    assert turns["a3"][-1]["avoided"] >= 1
    finish = sum(outcome.finishing_times.values())
    assert outcome.objective == pytest.approx(finish, rel=1e-9)    # unit weights: the sum of finishing times
    alone = replace(schema.load("table1_case2"), vehicles=schema.load("table1_case2").vehicles[:1])
    first = solve_scenario(alone, SolveOptions(planner="prioritized"))
    assert outcome.finishing_times["a1"] == pytest.approx(first.finishing_times["a1"], abs=1e-9)   # a1 alone, kept


def test_an_unknown_planner_is_refused():
    with pytest.raises(ModelgenError, match="unknown planner 'greedy'"):
        solve_scenario("table1_case1", SolveOptions(planner="greedy"))


def test_the_indexed_certification_matches_every_pair_with_fixed_vehicles():
    from modelgen.trajectory import allpairs, rounds

    sc = schema.load("table1_case3")
    prob = problem.build(sc, pairs=np.zeros((0, 4)), fixed=frozenset({0, 2}))
    guesses = pipeline.initial_guesses(sc)
    indexed, every = rounds.certification(prob, guesses), allpairs.certification(prob, guesses)
    assert (indexed.in_nlp, indexed.proved, indexed.certified) == (every.in_nlp, every.proved, every.certified)
    np.testing.assert_array_equal(indexed.uncertified, every.uncertified)
    near = rounds.near_pairs(prob, guesses, np.inf)       # every pair outside the NLP that can meet in time
    np.testing.assert_array_equal(near, allpairs.near_pairs(prob, guesses, np.inf))
    assert len(near) and not ((near[:, 0] == 0) & (near[:, 1] == 2)).any()   # two fixed vehicles


def test_a_control_effort_objective_is_refused_by_the_prioritized_planner():
    with_effort = replace(schema.load("table1_case2"), effort=0.1)
    with pytest.raises(ModelgenError, match="minimum-time objective only"):
        solve_scenario(with_effort, SolveOptions(planner="prioritized"))
