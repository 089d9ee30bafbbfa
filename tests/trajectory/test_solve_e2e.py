"""End to end with the real driver, through `modelgen solve`: the four paper scenarios and pruning."""
import json
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from modelgen import cli, solvers
from modelgen.errors import SolverNotFoundError

try:
    solvers.find_solver()
except SolverNotFoundError:
    pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)", allow_module_level=True)

# Paper's finishing times (Section V-B); ours must be within half a second of them
PAPER_TIMES = {
    "table1_case1": {"a1": 19.0, "a2": 11.0},
    "table1_case2": {"a1": 19.0, "a2": 15.0, "a3": 20.0},
    "table1_case3": {"a1": 29.0, "a2": 15.0, "a3": 20.0},
}
TOLERANCE_S = 0.5
# The earlier reproduction with the double integrator, kept for comparison: its finishing times
DOUBLE_INTEGRATOR_TIMES = {
    "table1_double_integrator_case1": {"a1": 19.19, "a2": 11.01},
    "table1_double_integrator_case2": {"a1": 19.06, "a2": 15.19, "a3": 20.01},
    "table1_double_integrator_case3": {"a1": 29.09, "a2": 15.00, "a3": 20.00},
}


def run(name, folder, *extra):
    """`modelgen solve NAME --out DIR ...` as the console script runs it; returns (exit code, results.json)."""
    out = folder / Path(name).stem
    code = cli.main(["solve", name, "--out", str(out), *extra])
    return code, json.loads((out / "results.json").read_text())


def path_length(trajectory):
    """Length of the straight segments between a vehicle's evaluation points (m)."""
    xy = np.array([trajectory["eval_states"]["x"], trajectory["eval_states"]["y"]])
    return float(np.sum(np.hypot(*np.diff(xy, axis=1))))


@pytest.mark.parametrize("name", sorted(PAPER_TIMES))
def test_table1_case(name, tmp_path, capsys):
    code, r = run(name, tmp_path, "--paper")
    printed = capsys.readouterr().out
    assert code == 0 and r["status"] == "solved"
    assert r["avoidance"] == "all" and r["discretisation"]["eval_states"] == "substitute" and r["refinement_passes"] == 0
    for vehicle, t in PAPER_TIMES[name].items():
        assert abs(r["finishing_times"][vehicle] - t) <= TOLERANCE_S, (vehicle, r["finishing_times"])
        assert f"{vehicle} = {r['finishing_times'][vehicle]:.3f} s" in printed
    assert r["min_separation_ratio"] >= 1 - 1e-6
    assert r["min_separation_ratio_poly"] is not None
    assert r["reintegration_error"] < 0.05
    assert r["max_obstacle_incursion"] == 0.0
    for key in ("nl", "row", "col", "sol", "results", "trajectories", "relative_motion"):
        assert (tmp_path / name / r["files"][key].split("/")[-1]).exists(), key
    assert set(r["times"]) >= {"build", "write", "solve", "read"}
    assert r["pipeline_time_s"] == pytest.approx(sum(r["times"][k] for k in ("build", "write", "solve", "read")))
    assert "\t# problem" in (tmp_path / name / f"{name}.nl").read_text()  # the commented .nl


@pytest.mark.parametrize("name", sorted(PAPER_TIMES))
def test_table1_case_in_rounds_with_refinement(name, tmp_path):
    """The default setting: every left-out interval pair certified, the flown polynomials never
    closer than the separation; the paper's finishing times in cases 1 and 2, and in case 3 a lower
    total time than the paper setting's (a4 takes a shorter delay instead of a1)."""
    code, r = run(name, tmp_path, "--no-plots")
    if name == "table1_case3":
        paper = run(name, tmp_path / "paper", "--paper", "--no-plots")[1]
        assert r["objective"] < paper["objective"] - 5.0, (r["objective"], paper["objective"])
        assert r["finishing_times"]["a1"] < PAPER_TIMES[name]["a1"] - 5.0
    else:
        for vehicle, t in PAPER_TIMES[name].items():
            assert abs(r["finishing_times"][vehicle] - t) <= TOLERANCE_S, (vehicle, r["finishing_times"])
    assert r["avoidance"] == "rounds" and r["pairs_uncertified"] == 0
    assert r["pairs_in_nlp"] + r["pairs_certified"] >= len(r["trajectories"]) * (len(r["trajectories"]) - 1) // 2 * 36
    assert r["min_separation_ratio"] >= 1 - 1e-6
    assert r["status"] == "solved" and code == 0
    assert r["min_separation_ratio_poly"] >= 1.0   # nothing cuts into the separation disk


def test_table1_case3_delays_a1_by_a_longer_path(tmp_path):
    """An aircraft cannot stop: a1's ten seconds of delay in the paper's case 3 are flown, on a
    longer path than in case 2."""
    lengths = {name: path_length(run(name, tmp_path, "--paper", "--no-plots")[1]["trajectories"]["a1"])
               for name in ("table1_case2", "table1_case3")}
    assert lengths["table1_case3"] > 1.2 * lengths["table1_case2"]


@pytest.mark.parametrize("name", sorted(DOUBLE_INTEGRATOR_TIMES))
def test_double_integrator_cases_keep_their_finishing_times(name, tmp_path):
    code, r = run(name, tmp_path, "--paper", "--no-plots")
    assert code == 0 and r["status"] == "solved"
    for vehicle, t in DOUBLE_INTEGRATOR_TIMES[name].items():
        assert abs(r["finishing_times"][vehicle] - t) <= 0.05, (vehicle, r["finishing_times"])
    assert r["reintegration_error"] < 1e-6


def test_fig3_waits_for_the_large_obstacle(tmp_path):
    code, r = run("fig3_obstacles", tmp_path)
    assert code == 0 and r["status"] == "solved"
    assert r["max_obstacle_incursion"] <= 1e-6
    assert r["max_obstacle_incursion_poly"] <= 1e-2
    assert r["reintegration_error"] < 0.15
    spec = tomllib.loads((resources.files("modelgen.scenarios") / "fig3_obstacles.toml").read_text())
    large = next(o for o in spec["obstacles"] if o["name"] == "large")
    face = large["center"][0] - large["half_widths"][0]
    tr = r["trajectories"]["ac1"]
    t, x = np.array(tr["eval_times"]), np.array(tr["eval_states"]["x"])
    assert np.all(x[t < large["time"][1]] <= face + 1.0)  # held back while the obstacle exists
    assert x[-1] > face + 2 * large["half_widths"][0]  # then flies through where it was
    assert (tmp_path / "fig3_obstacles" / "x_time.png").exists()


def test_pruning_changes_no_solution(tmp_path):
    """Interval pairs that can never overlap in time are dropped; the pruned optimum is separated on
    the full problem's dense grid and as good. The two NLPs start Ipopt on different paths, and this
    encounter has neighbouring local optima (a1 19.024 s or 19.034 s; objectives 2.4e-4 apart), so the
    objectives are compared to 1e-5 relative, not to the last digit."""
    raw = tomllib.loads((resources.files("modelgen.scenarios") / "table1_case2.toml").read_text())
    for v in raw["vehicles"]:
        v["duration"] = [12.0, 24.0]
    raw["vehicles"][2]["start_time"] = 4.0
    path = tmp_path / "staggered.json"
    path.write_text(json.dumps(raw))
    results = {}
    for flag in ("--prune", "--no-prune"):
        code, results[flag] = run(str(path), tmp_path / flag.strip("-"), flag, "--no-plots", "--paper")
        assert code == 0
    pruned, full = results["--prune"], results["--no-prune"]
    assert pruned["n_cons"] < full["n_cons"]
    assert pruned["objective"] == pytest.approx(full["objective"], rel=1e-5)
    for name, t in full["finishing_times"].items():
        assert pruned["finishing_times"][name] == pytest.approx(t, abs=0.02)
    assert pruned["min_separation_ratio"] >= 0.99


def _write(tmp_path, raw):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(raw))
    return str(path)


def test_polygon_and_moving_obstacles(tmp_path):
    """A convex polygon in the way and a disk moving across the route; no incursion while they exist."""
    raw = {
        "scaling": {"length": 10.0},
        "discretisation": {"elements": 2, "nodes": 6, "eval_points": 15},
        "vehicles": [{"model": "planar", "start": {"x": 0, "y": 0, "vx": 10, "vy": 0}, "goal": {"x": 200, "y": 0},
                      "duration": [5, 60]}],
        "obstacles": [
            {"name": "poly", "shape": "polygon", "center": [70, 2], "vertices": [[55, -10], [85, -15], [90, 10], [60, 15]]},
            {"name": "mover", "shape": "disk", "center": [150, -60], "radius": 10, "velocity": [0, 4],
             "time": [0, 40]},
        ],
    }
    code, r = run(_write(tmp_path, raw), tmp_path)
    assert code == 0 and r["status"] == "solved"
    assert r["max_obstacle_incursion"] <= 1e-6
    assert r["finishing_times"]["a1"] > 20.0  # it had to go round


def test_planar_aircraft_model_solves_the_double_integrator_case1_from_potential_fields(tmp_path):
    raw = tomllib.loads((resources.files("modelgen.scenarios") / "table1_double_integrator_case1.toml").read_text())
    for v in raw["vehicles"]:
        vx, vy = v["start"].pop("vx"), v["start"].pop("vy")
        v["model"] = "planar_aircraft"
        v["params"] = {"vmin": 5.0, "vmax": 10.0, "amax": 3.0, "turn_max": 0.6}
        v["start"].update(V=float(np.hypot(vx, vy)), psi=float(np.arctan2(vy, vx)))
    code, r = run(_write(tmp_path, raw), tmp_path, "--init", "potential")
    assert code == 0 and r["status"] == "solved"
    assert r["min_separation_ratio"] >= 0.99
    assert r["reintegration_error"] < 0.05


def test_bad_scenario_field_is_a_user_error(tmp_path, capsys):
    raw = tomllib.loads((resources.files("modelgen.scenarios") / "table1_case1.toml").read_text())
    raw["vehicles"][1]["goal"]["z"] = 3.0
    code = cli.main(["solve", _write(tmp_path, raw), "--out", str(tmp_path / "out")])
    assert code == 2
    assert "vehicles[1].goal.z: unknown state of model 'planar_aircraft'" in capsys.readouterr().err
