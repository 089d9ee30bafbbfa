"""Sweep specs without a cluster: folders, generators with seeds, grids over a base scenario, identities."""
from __future__ import annotations

import json

import pytest

from modelgen.errors import ScenarioError
from modelgen.scenarios.generators import generate
from modelgen.sweep import load_cases


def test_generator_seeds_range_and_a_list_parameter_make_the_product(tmp_path):
    spec = tmp_path / "sweep.toml"
    spec.write_text('[generator]\nkind = "random"\nseeds = {start = 3, stop = 6}\ninitial = ["straight", "potential"]\n')
    cases = load_cases(spec)
    assert [c.name for c in cases[:2]] == ["random_3_initial_straight", "random_3_initial_potential"]
    assert len(cases) == 6 and all(c.error is None for c in cases)
    assert cases[1].parameters == {"kind": "random", "seed": 3, "initial": "potential", "vehicles": 5}
    assert cases[1].raw["initial"] == {"method": "potential"} and cases[1].raw["name"] == cases[1].name
    assert [c.identity for c in load_cases(spec)] == [c.identity for c in cases]


def test_grid_over_a_bundled_base_applies_field_paths(tmp_path):
    spec = tmp_path / "grid.toml"
    spec.write_text('base = "table1_case1"\n[grid]\n"separation.distance" = [5, 10.5]\n'
                    '"discretisation.eval_points" = [7]\n"initial.method" = ["straight", "potential"]\n')
    cases = load_cases(spec)
    assert len(cases) == 4 and all(c.error is None for c in cases)
    first = cases[0]
    assert first.name == "table1_case1_distance_5_method_straight"
    assert first.raw["separation"]["distance"] == 5 and first.raw["discretisation"]["eval_points"] == 7
    assert cases[3].name == "table1_case1_distance_10_5_method_potential"
    assert cases[3].parameters["separation.distance"] == 10.5
    assert len({c.digest for c in cases}) == 4


def test_a_folder_case_keeps_its_identity_until_its_content_changes(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps(generate("random", seed=11)))
    (tmp_path / "b.json").write_text(json.dumps(generate("random", seed=14)))
    before = {c.name: c.identity for c in load_cases(tmp_path)}
    raw = generate("random", seed=14)
    raw["discretisation"]["eval_points"] = 9
    (tmp_path / "b.json").write_text(json.dumps(raw))
    after = {c.name: c.identity for c in load_cases(tmp_path)}
    assert after["a"] == before["a"] and after["b"] != before["b"]


def test_invalid_and_unreadable_files_are_cases_with_their_error(tmp_path):
    raw = generate("random", seed=11)
    raw["vehicles"][0]["goal"]["z"] = 1.0
    (tmp_path / "bad.json").write_text(json.dumps(raw))
    (tmp_path / "broken.toml").write_text("vehicles = [\n")
    bad, broken = load_cases(tmp_path)
    assert "vehicles[0].goal.z" in bad.error and bad.name == "bad"
    assert "cannot read" in broken.error and broken.raw is None


@pytest.mark.parametrize(("text", "message"), [
    ('kind = "random"\n', "unknown field"),
    ('base = "table1_case1"\n[generator]\nkind = "random"\n', "either"),
    ('[generator]\nkind = "spiral"\n', "unknown generator"),
    ('[generator]\nkind = "random"\nseeds = [1]\nspeed = [2]\n',
     r"generator.speed: generator 'random' has no parameter 'speed'; its parameters: seeds, initial, eval_points"),
    ('[generator]\nkind = "crossing"\nn = [4]\n', r"generator 'crossing' needs seeds \(its parameters: n, seeds, "),
    ('[generator]\nkind = "ring"\nn = [4]\nseeds = [1, 2]\n', "generator 'ring' has no parameter 'seeds'"),
    ('base = "table1_case1"\n[grid]\n"initial.method" = []\n', "empty"),
    ('base = "table1_case1"\n[grid]\n"initial.method" = "straight"\n', "list of values"),
])
def test_spec_mistakes_are_scenario_errors(tmp_path, text, message):
    spec = tmp_path / "sweep.toml"
    spec.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load_cases(spec)
