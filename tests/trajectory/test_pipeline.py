"""solve_scenario: the one trajectory pipeline, its time limit, its result, and what it never does again (parse the .nl)."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from modelgen import solvers
from modelgen.errors import SolverNotFoundError
from modelgen.nl import reader
from modelgen.scenarios import generators
from modelgen.trajectory import STAGES, SolveOptions, pipeline, problem, solve_scenario

try:
    solvers.find_solver()
except SolverNotFoundError:
    pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)", allow_module_level=True)

REPO = Path(__file__).resolve().parents[2]


def test_stages_are_reported_once_each_in_order_and_the_result_matches_results_json(tmp_path):
    seen = []
    outcome = solve_scenario("table1_case1", SolveOptions(out_dir=tmp_path, paper=True),
                             lambda stage, message, seconds: seen.append((stage, message, seconds)))
    assert [s for s, _, _ in seen] == [s for s in STAGES if s not in ("certify", "refine", "plots")]   # paper: one NLP
    assert all(seconds >= 0 and message for _, message, seconds in seen)
    assert outcome.status == "solved" and outcome.has_point
    written = json.loads((tmp_path / "results.json").read_text())
    assert written == json.loads(json.dumps(outcome.to_json()))
    assert written["finishing_times"] == pytest.approx(outcome.finishing_times)
    assert written["solver_options"]["linear_solver"] == "ldlt"   # the bundled profile's trajectory default
    assert "acceptable_tol" not in written["solver_options"]      # the rounds' acceptable stop: rounds only
    assert abs(outcome.finishing_times["a1"] - 19.0) < 0.25 and abs(outcome.finishing_times["a2"] - 11.0) < 0.25


def test_a_temporary_folder_is_removed_and_no_files_are_claimed():
    outcome = solve_scenario("table1_case1", SolveOptions())
    assert outcome.status == "solved" and outcome.files == {}


def test_the_written_nl_is_never_parsed_again(monkeypatch, tmp_path):
    def refuse(*_args, **_kwargs):
        raise AssertionError("read_nl called during a solve")

    monkeypatch.setattr(reader, "read_nl", refuse)
    monkeypatch.setattr(solvers, "read_nl", refuse)
    outcome = solve_scenario("table1_case2", SolveOptions(out_dir=tmp_path))
    monkeypatch.undo()
    assert outcome.status == "solved"
    from_file = solvers.objective_at(reader.read_nl(tmp_path / "table1_case2.nl"), outcome.result.sol)
    assert outcome.objective_scaled == pytest.approx(from_file, rel=1e-12)


def test_a_limit_in_the_solver_leaves_results_json_with_the_last_point_checked(tmp_path, monkeypatch):
    """The checks after the limit (about 0.5 s here) get a margin that a loaded machine cannot use up."""
    monkeypatch.setattr(pipeline, "LIMIT_MARGIN_S", 10.0)
    ring = generators.build("ring", n=12)   # every interval pair, one solve: about 25 s in the solver
    start = time.perf_counter()
    solve_scenario(ring, SolveOptions(comments=False, paper=True, solver_options={"max_iter": 0}))
    limit = 2 * (time.perf_counter() - start) + 1.0   # past the build and write, well before the optimum
    options = SolveOptions(out_dir=tmp_path, time_limit=limit, comments=False, paper=True)
    outcome = solve_scenario(ring, options)
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["status"] == "limit" and written["solve_result_num"] == 402
    assert written["has_point"] and written["limit"]["stage"] == "solve" and written["limit"]["kind"] == "time"
    assert written["min_separation_ratio"] is not None and len(written["trajectories"]) == 12
    assert "plots" not in written["times"]   # no figures once the time is up
    assert outcome.wall_time_s - outcome.times["checks"] < limit + 4.0   # the solver stopped at the limit


def test_the_iteration_limit_is_retried_with_the_profiles_other_options_and_reported_as_such(tmp_path):
    outcome = solve_scenario("table1_case1", SolveOptions(out_dir=tmp_path, paper=True,
                                                          solver_options={"max_iter": 3}))
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["status"] == "limit" and written["solve_result_num"] == 400
    assert written["limit"]["kind"] == "iterations" and "seconds" not in written["limit"]
    assert [r["attempts"] for r in written["rounds"]] == [2]
    assert outcome.iterations == 6   # both attempts count


@pytest.mark.parametrize("limit, code", [("max_cpu_time", 401), ("max_wall_time", 402)])
def test_a_limit_the_solver_was_given_by_the_user_is_the_solvers_not_the_cases(tmp_path, limit, code):
    solve_scenario("table1_case1", SolveOptions(out_dir=tmp_path, paper=True,
                                                solver_options={limit: 1e-9}))
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["status"] == "limit" and written["solve_result_num"] == code
    assert written["limit"]["kind"] == "solver" and "seconds" not in written["limit"]
    assert [r["attempts"] for r in written["rounds"]] == [1]   # only the iteration limit is retried


@pytest.mark.parametrize("seed, initial", [(24, "potential"), (416, "potential"), (818, "straight")])
def test_encounters_whose_first_attempt_ends_without_a_solution_are_solved_by_the_retry(seed, initial):
    """Here the first attempts end at the iteration limit (24: 3,000 iterations at a dual
    infeasibility of 0.06), in a failed restoration phase (416, 818), and the monotone update alone
    does not rescue them; with ldlt's METIS order the retry does."""
    outcome = solve_scenario(generators.build("random", seed=seed, initial=initial),
                             SolveOptions(comments=False))
    assert outcome.status == "solved" and outcome.limit is None
    assert outcome.checks["separation"]["min_ratio_poly"] >= 0.99


def test_a_limit_before_the_solve_says_there_is_no_point(tmp_path):
    solve_scenario("table1_case1", SolveOptions(out_dir=tmp_path, time_limit=0.0))
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["status"] == "limit" and not written["has_point"]
    assert written["limit"]["stage"] == "initial"
    assert written["limit"]["kind"] == "time" and written["limit"]["seconds"] == 0.0
    assert "no point was computed" in written["limit"]["message"]
    assert written["trajectories"] == {} and written["min_separation_ratio"] is None


def test_a_python_stage_past_the_limit_is_interrupted(monkeypatch, tmp_path):
    def slow_build(*_args, **_kwargs):
        time.sleep(30)

    monkeypatch.setattr(problem, "build", slow_build)
    start = time.perf_counter()
    outcome = solve_scenario("table1_case1", SolveOptions(out_dir=tmp_path, time_limit=0.5, stop_grace=0.5))
    assert time.perf_counter() - start < 0.5 + pipeline.LIMIT_MARGIN_S + 1.0
    assert outcome.status == "limit" and outcome.limit["stage"] == "build"   # the limit struck inside it
    assert json.loads((tmp_path / "results.json").read_text())["status"] == "limit"


def _children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


ITERATION_ROW = re.compile(r"^\s*\d+r?\s+[-+]?\d\.\d+e[-+]\d+")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_a_signal_to_modelgen_solve_leaves_no_solver_behind(tmp_path, sig):
    """SIGTERM and SIGINT stop the solver on the way out; SIGKILL leaves that to the kernel, which the
    bundled driver asked (``--die-with-parent``) to kill it with its parent. The signal goes once the
    solver prints its iterations (``--log``), however long the build before took."""
    path = tmp_path / "ring.json"
    path.write_text(json.dumps(generators.ring(12)))
    command = [sys.executable, "-m", "modelgen", "solve", str(path), "--out", str(tmp_path / "out"), "--no-plots",
               "--paper", "--log"]   # one long solve (about 10 s): rounds of a second each could all end before the signal
    process = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # nohup hands it on ignored
    try:
        seen = []
        for line in process.stdout:
            seen.append(line)
            if ITERATION_ROW.match(line):
                break
        else:
            pytest.fail("the solver never printed an iteration:\n" + "".join(seen[-20:]))
        solvers_running = [c for c in _children(process.pid) if "ipopt" in _cmdline(c)]
        assert len(solvers_running) == 1, solvers_running
        process.send_signal(sig)
        process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    gone = time.monotonic() + 60   # a deadline for a solver that would otherwise run on; the kernel's kill takes ms
    while _alive(solvers_running[0]) and time.monotonic() < gone:
        time.sleep(0.05)
    assert not _alive(solvers_running[0]), "the solver outlived modelgen"
    assert process.returncode != 0


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text()
    except OSError:
        return ""


def test_a_conflicting_pair_left_out_is_found_and_added(tmp_path):
    """With a margin too small to select anything, the first NLP has no avoidance and its answer flies
    through the other vehicles: the certification finds those interval pairs, the next round adds them,
    and the final answer is separated with every left-out pair certified."""
    from dataclasses import replace

    from modelgen.trajectory import scenario as schema

    sc = schema.load("table1_case2")
    sc = replace(sc, avoidance=replace(sc.avoidance, initial_margin=1e-9, margin=1e-9))
    outcome = solve_scenario(sc, SolveOptions(out_dir=tmp_path, refine=False))
    rounds = outcome.to_json()["rounds"]
    assert rounds[0]["pairs_in_nlp"] == 0 and len(rounds) >= 2
    assert rounds[-1]["pairs_in_nlp"] > 0
    assert outcome.status == "solved" and outcome.pairs_uncertified == 0
    assert outcome.checks["separation"]["min_ratio"] >= 1 - 1e-6
    used = outcome.to_json()["solver_options"]
    assert used["mu_strategy"] == "adaptive" and used["acceptable_tol"] == "1e-4"   # the rounds' defaults


def test_each_round_is_certified_as_a_stage_and_records_the_drivers_statistics(tmp_path):
    """In rounds every solved round gets a ``certify`` line (and a ``refine`` line with refinement
    on); its record in results.json carries the driver's statistics of each attempt."""
    seen = []
    outcome = solve_scenario("table1_case2", SolveOptions(out_dir=tmp_path, avoidance="rounds"),
                             lambda stage, message, seconds: seen.append((stage, message)))
    stages = [stage for stage, _ in seen]
    solved_rounds = [r for r in outcome.rounds if r["status"] in ("solved", "solved_doubtful")]
    assert stages.count("certify") == len(solved_rounds) and stages.count("refine") == len(solved_rounds)
    assert stages.index("read") < stages.index("certify") < stages.index("checks")
    assert "to add" in dict(seen)["certify"] and outcome.times["certify"] > 0
    for record in outcome.rounds:
        (stats,) = record["solver_stats"]
        assert stats["iterations"] == record["iterations"] and stats["ldlt_factorizations"] > 0
        assert stats["ldlt_factor_entries"] > 0
    assert not list(tmp_path.glob("*.stats.json"))   # read and removed


def test_certification_flags_the_pairs_an_unconstrained_answer_violates():
    import numpy as np

    from modelgen.trajectory import problem, rounds
    from modelgen.trajectory import scenario as schema

    sc = schema.load("table1_case2")
    guesses = pipeline.initial_guesses(sc)
    prob = problem.build(sc, pairs=np.zeros((0, 4)))
    found = rounds.certification(prob, guesses)          # straight lines that meet: some pairs conflict
    assert found.n_uncertified > 0 and found.in_nlp == 0
    near = rounds.near_pairs(prob, guesses, 1.0)
    assert rounds.contains(near, found.uncertified).all()   # an uncertified pair truly comes closer than d


def test_a_first_round_infeasible_from_straight_lines_is_planned_again_from_potential_fields(tmp_path):
    """Two vehicles that start 4 m apart (the separation is 10 m): no guess can make the NLP
    feasible, so the plan from straight lines ends locally infeasible in round 1, is planned again
    from potential fields, and ends so again; the note says what happened, the totals count both
    plans, and a plan from potential fields is not planned again."""
    from dataclasses import replace

    from modelgen.trajectory import scenario as schema

    sc = schema.load("table1_case2")
    first, second, *rest = sc.vehicles
    tight = replace(sc, vehicles=(first, replace(second, start={**first.start, "x": 4.0, "y": 0.0}), *rest))
    seen = []
    outcome = solve_scenario(tight, SolveOptions(out_dir=tmp_path), on_stage=lambda s, m, _: seen.append((s, m)))
    assert outcome.status == "infeasible" and outcome.scenario.initial == "potential"
    assert re.fullmatch(r"from the straight-line guess round 1 ended infeasible after (\d+) iterations; "
                        r"planned again from potential fields", outcome.initial_note)
    before = int(re.search(r"after (\d+) iterations", outcome.initial_note).group(1))
    assert 0 < before < outcome.iterations and len(outcome.rounds) == 1   # the second plan's round
    assert [m.split()[0] for s, m in seen if s == "initial"] == ["straight", "from", "potential"]
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["initial"] == "potential" and written["initial_note"] == outcome.initial_note
    again = solve_scenario(replace(tight, initial="potential"), SolveOptions())
    assert again.status == "infeasible" and again.initial_note is None
