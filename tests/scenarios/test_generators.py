"""Generated scenarios: they parse, are seeded, keep ring/random as they were, and crossing traffic
keeps its geometry and spacing rules."""
import json
from pathlib import Path

import numpy as np
import pytest

from modelgen.errors import ScenarioError
from modelgen.scenarios import generators as gen
from modelgen.trajectory import scenario as sc

# ring(n, eval_points, initial) and random_encounter(seed, initial) as the benchmarks generated them
# (without the name field, which the generators add).
EXPECTED = json.loads((Path(__file__).with_name("encounters_expected.json")).read_text())

SIZES = (2, 5, 20, 50, 100)
SEEDS = range(12)
# The documented crossing rules: two times are close within 4 separations at 8 m/s (5 s); close
# starts are 40 m apart, close earliest arrivals (at 10 m/s) end 30 m apart.
CLOSE_TIME = 5.0
START_SPACING, GOAL_SPACING = 40.0, 30.0


def points(raw, key):
    return np.array([[v[key]["x"], v[key]["y"]] for v in raw["vehicles"]])


def sides(xy, half):
    """The side (0 south, 1 east, 2 north, 3 west) each point lies on, and its distance from it."""
    gaps = np.abs(np.column_stack([xy[:, 1] + half, xy[:, 0] - half, xy[:, 1] - half, xy[:, 0] + half]))
    return gaps.argmin(axis=1), gaps.min(axis=1)


def square_half(raw):
    return float(np.abs(points(raw, "start")).max())


@pytest.mark.parametrize("kind, params", [
    ("ring", {"n": 6}), ("ring", {"n": 4, "eval_points": 11, "initial": "potential"}),
    ("random", {"seed": 3}), ("random", {"seed": 8, "elements": 3, "nodes": 4}),
    ("crossing", {"n": 1, "seed": 0}), ("crossing", {"n": 20, "seed": 3}),
    ("crossing", {"n": 7, "seed": 2, "elements": 1, "nodes": 7, "eval_points": 9, "initial": "potential"}),
])
def test_generated_scenarios_parse(kind, params, tmp_path):
    raw = gen.generate(kind, **params)
    scenario = gen.build(kind, **params)
    assert scenario.name == raw["name"] and len(scenario.vehicles) == len(raw["vehicles"])
    d = scenario.discretisation
    assert (d.elements, d.nodes, d.eval_points) == (params.get("elements", 2), params.get("nodes", 5),
                                                    params.get("eval_points", 7))
    assert scenario.initial == params.get("initial", "straight")
    assert scenario.separation.shape == "disk" and scenario.separation.distance == 10.0 and scenario.length == 10.0
    for spec, vehicle in zip(scenario.vehicles, raw["vehicles"]):
        assert spec.model.name == "planar" and spec.params["vmax"] == 10.0 and spec.params["amax"] == 3.0
        assert spec.start_time == vehicle.get("start_time", 0.0)
        distance = np.hypot(spec.goal["x"] - spec.start["x"], spec.goal["y"] - spec.start["y"])
        assert spec.duration == pytest.approx((1.0, 6 * distance / 10.0 + 30))
    path = tmp_path / "any_file_name.json"
    path.write_text(json.dumps(raw))
    assert sc.load(str(path)).name == raw["name"]


def test_names():
    assert gen.ring(20)["name"] == "ring_20"
    assert gen.random_encounter(7)["name"] == "random_7"
    assert gen.crossing(50, 3)["name"] == "crossing_50_s3"
    assert set(gen.GENERATORS) == {"ring", "random", "crossing"}


@pytest.mark.parametrize("case", EXPECTED, ids=lambda c: f"{c['kind']}{c['args']}")
def test_ring_and_random_are_as_the_benchmarks_had_them(case):
    function = gen.ring if case["kind"] == "ring" else gen.random_encounter
    raw = function(*case["args"])
    assert raw.pop("name") == f"{case['kind']}_{case['args'][0]}"
    assert_same(raw, case["scenario"])


def assert_same(got, expected, where="scenario"):
    """Equal structure and strings; numbers equal to the last bits a processor's libm may round differently."""
    if isinstance(expected, dict):
        assert isinstance(got, dict) and got.keys() == expected.keys(), where
        for key in expected:
            assert_same(got[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(got, list) and len(got) == len(expected), where
        for i, (g, e) in enumerate(zip(got, expected)):
            assert_same(g, e, f"{where}[{i}]")
    elif isinstance(expected, float):
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12), where
    else:
        assert got == expected, where


def test_unknown_generator_or_parameter_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="unknown scenario generator 'spiral'.*crossing, random, ring"):
        gen.build("spiral", n=3)
    with pytest.raises(ScenarioError, match="'crossing'.*vehicles"):
        gen.build("crossing", n=3, seed=1, vehicles=3)


@pytest.mark.parametrize("n", SIZES)
def test_seeds_are_deterministic_and_differ(n):
    runs = [gen.crossing(n, seed) for seed in SEEDS]
    assert runs == [gen.crossing(n, seed) for seed in SEEDS]
    layouts = {points(raw, "start").tobytes() + points(raw, "goal").tobytes() for raw in runs}
    assert len(layouts) == len(runs)
    assert gen.random_encounter(5) == gen.random_encounter(5) != gen.random_encounter(6)


@pytest.mark.parametrize("n", SIZES)
def test_crossing_starts_and_goals_lie_on_different_sides(n):
    for seed in SEEDS:
        raw = gen.crossing(n, seed)
        half = square_half(raw)
        assert 2 * half == pytest.approx(60.0 * np.sqrt(n))
        start_side, start_gap = sides(points(raw, "start"), half)
        goal_side, goal_gap = sides(points(raw, "goal"), half)
        assert start_gap.max() < 1e-9 and goal_gap.max() < 1e-9
        assert np.abs(points(raw, "goal")).max() <= half + 1e-9
        assert (start_side != goal_side).all()
        assert len(set(start_side)) > 1 or n < 5


def test_crossing_square_side_grows_with_root_n():
    sizes = np.array([1, 2, 4, 9, 16, 25, 100])
    halves = np.array([square_half(gen.crossing(int(n), 1)) for n in sizes])
    assert 2 * halves / np.sqrt(sizes) == pytest.approx(np.full(sizes.size, 60.0), rel=1e-3)
    assert 2 * square_half(gen.crossing(9, 1, side_per_root=80.0)) == pytest.approx(240.0)
    assert gen.crossing_side(9) == pytest.approx(180.0) and gen.crossing_side(9, 80.0) == pytest.approx(240.0)


@pytest.mark.parametrize("n", SIZES)
def test_crossing_spacing_and_entry_rules(n):
    close_pairs = 0
    for seed in SEEDS:
        raw = gen.crossing(n, seed)
        starts, goals = points(raw, "start"), points(raw, "goal")
        t0 = np.array([v["start_time"] for v in raw["vehicles"]])
        velocity = np.array([[v["start"]["vx"], v["start"]["vy"]] for v in raw["vehicles"]])
        route = np.linalg.norm(goals - starts, axis=1)
        assert (np.diff(t0) >= 0).all() and t0.min() >= 0 and t0.max() <= 5.0 * np.sqrt(n)
        assert [v["name"] for v in raw["vehicles"]] == [f"a{i + 1}" for i in range(n)]
        assert np.linalg.norm(velocity, axis=1) == pytest.approx(np.full(n, 8.0))
        assert velocity == pytest.approx(8.0 * (goals - starts) / route[:, None])
        assert route.min() >= 0.5 * 60.0 * np.sqrt(n) - 1e-9
        pairs = np.triu_indices(n, 1)
        close_start = np.abs(t0[:, None] - t0[None])[pairs] < CLOSE_TIME
        start_gap = np.linalg.norm(starts[:, None] - starts[None], axis=-1)[pairs]
        assert (start_gap[close_start] >= START_SPACING).all()
        arrival = t0 + route / 10.0
        close_goal = np.abs(arrival[:, None] - arrival[None])[pairs] < CLOSE_TIME
        goal_gap = np.linalg.norm(goals[:, None] - goals[None], axis=-1)[pairs]
        assert (goal_gap[close_goal] >= GOAL_SPACING).all()
        close_pairs += int(close_start.sum() + close_goal.sum())
    assert close_pairs > 0


def test_crossing_too_dense_to_place_is_an_error():
    with pytest.raises(ValueError, match="too small"):
        gen.crossing(30, 0, side_per_root=5.0)
