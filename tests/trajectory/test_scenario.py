"""Scenario files: bundled ones load by stem, and every invalid field is named in the error."""
import json

import pytest

from modelgen.trajectory import scenario as sc

TABLE1 = ["table1_case1", "table1_case2", "table1_case3"]
DOUBLE_INTEGRATOR = [name.replace("table1_", "table1_double_integrator_") for name in TABLE1]
BUNDLED = ["fig3_obstacles", *TABLE1, *DOUBLE_INTEGRATOR]


def test_bundled_scenarios_load_by_stem():
    assert set(BUNDLED) <= set(sc.bundled_names())
    for name in BUNDLED:
        s = sc.load(name)
        assert s.name == name and s.vehicles


@pytest.mark.parametrize("names, model", [(TABLE1, "planar_aircraft"), (DOUBLE_INTEGRATOR, "planar")])
def test_table1_cases_follow_the_paper_setup(names, model):
    """Aircraft that cannot stop for Table I; the double-integrator cases are kept beside them."""
    for name, count in zip(names, (2, 3, 4)):
        s = sc.load(name)
        assert len(s.vehicles) == count
        d = s.discretisation
        assert (d.elements, d.nodes, d.eval_points) == (2, 5, 7)
        assert s.initial == "straight" and all(v.model.name == model for v in s.vehicles)
    case2, case3 = sc.load(names[1]), sc.load(names[2])
    assert [(v.name, v.start, v.goal) for v in case3.vehicles[:3]] == [(v.name, v.start, v.goal) for v in case2.vehicles]


def test_scenario_from_a_file_path(tmp_path):
    raw = {"vehicles": [{"model": "planar", "start": {"x": 0, "y": 0}, "goal": {"x": 10, "y": 0},
                         "duration": [1, 10]}]}
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(raw))
    s = sc.load(str(path))
    assert s.name == "mine" and s.vehicles[0].name == "a1" and s.separation is None


def _base():
    return {
        "separation": {"distance": 10.0},
        "vehicles": [
            {"name": "a1", "model": "planar", "start": {"x": 0, "y": 0}, "goal": {"x": 10, "y": 0}, "duration": [1, 10]},
            {"name": "a2", "model": "planar", "start": {"x": 0, "y": 5}, "goal": {"x": 10, "y": 5}, "duration": [1, 10]},
        ],
    }


def test_the_two_avoidance_margins_are_read_apart():
    raw = _base()
    assert sc.parse(raw, "test.toml", "test").avoidance == sc.AvoidanceSpec("rounds", 2.0, 1.3, 12)
    raw["avoidance"] = {"initial_margin": 3.0, "margin": 1.1}
    read = sc.parse(raw, "test.toml", "test").avoidance
    assert (read.initial_margin, read.margin) == (3.0, 1.1)


@pytest.mark.parametrize("edit, field", [
    (lambda r: r["vehicles"][1]["goal"].update(z=1.0), "vehicles[1].goal.z"),
    (lambda r: r["vehicles"][0].update(model="blimp"), "vehicles[0].model"),
    (lambda r: r["vehicles"][0].update(params={"wingspan": 3}), "vehicles[0].params.wingspan"),
    (lambda r: r["vehicles"][0].update(duration=[5, 1]), "vehicles[0].duration"),
    (lambda r: r["vehicles"][1]["start"].pop("y"), "vehicles[1].start.y"),
    (lambda r: r.update(discretisation={"nodes": 1}), "discretisation.nodes"),
    (lambda r: r.update(discretisation={"family": "gauss"}), "discretisation.family"),
    (lambda r: r.update(colour="red"), "colour"),
    (lambda r: r["separation"].update(distance=-1), "separation.distance"),
    (lambda r: r.pop("separation"), "separation"),
    (lambda r: r.update(obstacles=[{"shape": "cone", "center": [0, 0]}]), "obstacles[0].shape"),
    (lambda r: r.update(obstacles=[{"shape": "box", "center": [0, 0], "half_widths": [1]}]), "obstacles[0].half_widths"),
    (lambda r: r.update(obstacles=[{"shape": "disk", "center": [0, 0], "radius": 1, "time": [5, 1]}]), "obstacles[0].time"),
    (lambda r: r.update(obstacles=[{"shape": "box", "axes": ["x", "q"], "center": [0, 0], "half_widths": [1, 1]}]), "obstacles[0].axes"),
    (lambda r: r.update(initial={"method": "magic"}), "initial.method"),
    (lambda r: r.update(avoidance={"initial_margin": 0}), "avoidance.initial_margin"),
])
def test_validation_names_the_bad_field(edit, field):
    raw = _base()
    edit(raw)
    with pytest.raises(sc.ScenarioError) as err:
        sc.parse(raw, "test.toml", "test")
    assert f"test.toml: {field}:" in str(err.value)


def test_unknown_scenario_lists_the_bundled_ones():
    with pytest.raises(sc.ScenarioError, match="table1_case1"):
        sc.load("no_such_scenario")


@pytest.mark.parametrize("edit, field", [
    (lambda r: r["vehicles"][0].update(name="a 1"), "vehicles[0].name"),
    (lambda r: r.update(name="my/scene"), "name"),
    (lambda r: r["vehicles"][1].update(name="a1"), "vehicles"),
])
def test_names_must_be_usable_in_the_model(edit, field):
    raw = _base()
    edit(raw)
    with pytest.raises(sc.ScenarioError) as err:
        sc.parse(raw, "test.toml", "test")
    assert f"test.toml: {field}:" in str(err.value)


def test_a_file_stem_with_dashes_still_makes_a_valid_name():
    assert sc.parse(_base(), "x", "my-scene").name == "my_scene"
