"""Ctrl-C during ``modelgen sweep``: the cases done are kept, no solver is left running, the next run resumes."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import alive, generator_spec, journal, needs_solver, slow_solver, solver_pids

from modelgen.sweep import run_sweep

pytestmark = needs_solver
REPO = Path(__file__).resolve().parents[2]
SEEDS = (11, 14, 23, 27, 1)


def sweep_command(spec: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "modelgen", "sweep", str(spec), "--out", str(out), "--workers", "2",
            "--timeout", "60", "--no-progress", *extra]


def test_ctrl_c_keeps_the_cases_done_stops_every_solver_and_the_next_run_resumes(tmp_path, cluster):
    spec, out = generator_spec(tmp_path, SEEDS), tmp_path / "out"
    solver = slow_solver(tmp_path, 1.0)
    run = subprocess.Popen(sweep_command(spec, out, "--solver", str(solver), "--option", "linear_solver=ldlt"),
                           cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 90
    while not ((out / "sweep.jsonl").exists() and (out / "sweep.jsonl").read_text().strip()):
        assert run.poll() is None and time.monotonic() < deadline, run.communicate()
        time.sleep(0.05)
    os.killpg(run.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole foreground group
    _, stderr = run.communicate(timeout=60)
    assert run.returncode == 130, stderr[-2000:]
    assert "run again to resume" in stderr
    done = journal(out)
    assert 1 <= len(done) < len(SEEDS)
    time.sleep(0.5)
    assert not any(alive(pid) for pid in solver_pids(tmp_path))

    again = run_sweep(spec, out, scheduler=cluster.scheduler_address, timeout=60, progress=False)
    records = journal(out)
    assert sorted(r["name"] for r in records) == sorted(f"random_{seed}" for seed in SEEDS)
    assert records[:len(done)] == done and again.run["ran"] == len(SEEDS) - len(done)
    assert all(r["status"] == "solved" for r in records[len(done):])
