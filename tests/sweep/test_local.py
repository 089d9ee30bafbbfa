"""Sweeps on a real LocalCluster of two workers: every case once, resume, failures, a hanging solver."""
from __future__ import annotations

import json
import time

from conftest import alive, generator_spec, journal, needs_solver, solver_pids, stand_in_solver

from modelgen.scenarios.generators import generate
from modelgen.sweep import run_sweep

pytestmark = needs_solver


def test_a_folder_sweeps_once_per_case_and_a_changed_case_runs_again(tmp_path, cluster):
    spec = tmp_path / "spec"
    spec.mkdir()
    for seed in (11, 14, 23):
        (spec / f"enc{seed}.json").write_text(json.dumps(generate("random", seed=seed)))
    invalid = generate("random", seed=27)
    invalid["vehicles"][0]["goal"]["z"] = 1.0
    (spec / "invalid.json").write_text(json.dumps(invalid))
    out = tmp_path / "out"

    summary = run_sweep(spec, out, workers=2, timeout=60, progress=False)
    records = journal(out)
    assert sorted(r["name"] for r in records) == ["enc11", "enc14", "enc23", "invalid"]
    assert len({r["identity"] for r in records}) == 4
    by_name = {r["name"]: r for r in records}
    assert all(by_name[f"enc{s}"]["status"] == "solved" and by_name[f"enc{s}"]["succeeded"] for s in (11, 14, 23))
    assert by_name["invalid"]["status"] == "error" and "vehicles[0].goal.z" in by_name["invalid"]["message"]
    assert summary.run["workers"] == 2 and summary.run["ran"] == 3
    totals = json.loads((out / "sweep.json").read_text())["totals"]
    assert totals["cases"] == 4 and totals["succeeded"] == 3 and totals["success_rate"] == 0.75
    assert totals["percentiles"]["wall_time_s"]["p50"] > 0 and totals["worst_separation"]["poly"]["ratio"] >= 0.99
    assert "data:image/png;base64," in (out / "report.html").read_text()
    files = {p.name for p in (out / "cases" / "enc11").iterdir()}
    assert "results.json" in files and not any(name.endswith(".png") for name in files)
    nl_lines = (out / "cases" / "enc11" / "enc11.nl").read_text().splitlines()
    assert not any("#" in line for line in nl_lines[10:])  # comments only in the header

    changed = generate("random", seed=14)
    changed["discretisation"]["eval_points"] = 9
    (spec / "enc14.json").write_text(json.dumps(changed))
    again = run_sweep(spec, out, scheduler=cluster.scheduler_address, timeout=60, progress=False)
    records = journal(out)
    assert again.run["ran"] == 1 and len(records) == 5
    assert [r["name"] for r in records[4:]] == ["enc14"] and records[4]["status"] == "solved"
    assert len(again.cases) == 4 and again.cases[1]["identity"] == records[4]["identity"]


def test_a_hanging_solver_is_stopped_at_the_limit_and_the_case_recorded_as_limit(tmp_path, cluster):
    hang = stand_in_solver(tmp_path, "time.sleep(600)\n", "hang")
    out = tmp_path / "out"
    start = time.perf_counter()
    summary = run_sweep(generator_spec(tmp_path, (11, 14)), out, scheduler=cluster.scheduler_address,
                        timeout=2, stop_grace=1, solver=hang, progress=False)
    assert time.perf_counter() - start < 20
    assert [r["status"] for r in journal(out)] == ["limit", "limit"]
    assert summary.totals["failed"] == 2 and "time limit" in summary.cases[0]["message"]
    pids = solver_pids(tmp_path)
    assert len(pids) == 2 and not any(alive(pid) for pid in pids)


def test_the_sweeps_own_cluster_has_quiet_workers_with_one_blas_thread():
    from modelgen.sweep.run import QUIET, connect

    def worker_settings() -> dict:
        """Run in each worker; nested, so that it travels by value, not as an import of this module."""
        import os

        import dask
        return {"config": {key: dask.config.get(key) for key in QUIET},
                "blas": os.environ.get("OPENBLAS_NUM_THREADS")}

    with connect(workers=2) as client:
        settings = client.run(worker_settings)
    assert len(settings) == 2
    for worker in settings.values():
        assert worker == {"config": QUIET, "blas": "1"}
