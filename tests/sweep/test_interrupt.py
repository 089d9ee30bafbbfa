"""Ctrl-C during ``modelgen sweep``: one line and no traceback at any moment, the cases done are kept, no
solver is left running, the next run resumes."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import (alive, first_solves_others_wait, generator_spec, journal, needs_solver, sigint_default,
                      solver_pids, wait_for)

from modelgen.sweep import run_sweep

pytestmark = needs_solver
REPO = Path(__file__).resolve().parents[2]
SEEDS = (11, 14, 23, 27, 1)


def start_sweep(spec: Path, out: Path, solver: Path) -> subprocess.Popen:
    """``modelgen sweep`` in a process group of its own, as a terminal's foreground job."""
    return subprocess.Popen([sys.executable, "-m", "modelgen", "sweep", str(spec), "--out", str(out), "--workers", "2",
                             "--timeout", "120", "--no-progress", "--solver", str(solver)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=sigint_default)


def ctrl_c(run: subprocess.Popen) -> str:
    """What Ctrl-C in a terminal does (SIGINT to the whole foreground group); the sweep's stderr."""
    os.killpg(run.pid, signal.SIGINT)
    _, stderr = run.communicate(timeout=120)
    return stderr


def no_solver_left(folder: Path) -> bool:
    return not any(alive(pid) for pid in solver_pids(folder))


def test_ctrl_c_keeps_the_cases_done_stops_every_solver_and_the_next_run_resumes(tmp_path, cluster):
    spec, out = generator_spec(tmp_path, SEEDS), tmp_path / "out"
    run = start_sweep(spec, out, first_solves_others_wait(tmp_path))
    wait_for(lambda: run.poll() is not None or ((out / "sweep.jsonl").exists() and journal(out)), 180,
             "the first case's record")
    assert run.poll() is None, run.communicate()
    wait_for(lambda: len(solver_pids(tmp_path)) >= 2, 60, "a waiting solver")
    stderr = ctrl_c(run)
    assert run.returncode == 130, stderr[-2000:]
    assert "run again to resume" in stderr and "Traceback" not in stderr
    done = journal(out)
    assert len(done) == 1 and done[0]["status"] == "solved"
    # the waiting solvers would wait for ever: they must go with the sweep
    wait_for(lambda: no_solver_left(tmp_path), 60, "the sweep's solvers to end")

    again = run_sweep(spec, out, scheduler=cluster.scheduler_address, timeout=60, progress=False)
    records = journal(out)
    assert sorted(r["name"] for r in records) == sorted(f"random_{seed}" for seed in SEEDS)
    assert records[:len(done)] == done and again.run["ran"] == len(SEEDS) - len(done)
    assert all(r["status"] == "solved" for r in records[len(done):])


def test_ctrl_c_at_any_moment_of_the_start_prints_one_line(tmp_path):
    """From the imports to the cluster's start and the first solve: exit 130, one line on stderr, no
    traceback (an interrupted import, the workers' imports, Dask's atexit hook). The moments are
    fractions of the start as measured here, so that they fall in the same phases on a busy machine."""
    spec = generator_spec(tmp_path, SEEDS[:2])

    def fresh(name: str) -> tuple[Path, Path]:
        folder = tmp_path / name
        folder.mkdir()
        return folder, first_solves_others_wait(folder)

    folder, solver = fresh("measure")
    began = time.monotonic()
    run = start_sweep(spec, folder / "out", solver)
    wait_for(lambda: run.poll() is not None or solver_pids(folder), 180, "the first solver")
    start = time.monotonic() - began
    assert run.poll() is None, run.communicate()
    (folder / "release").touch()
    run.communicate(timeout=180)
    assert run.returncode == 0

    for fraction in (0.05, 0.15, 0.3, 0.5, 0.7, 0.9):
        folder, solver = fresh(f"at{fraction}")
        run = start_sweep(spec, folder / "out", solver)
        time.sleep(fraction * start)
        stderr = ctrl_c(run)
        lines = [line for line in stderr.splitlines() if line.strip()]
        if not (run.returncode == 130 and len(lines) == 1 and lines[0].startswith("modelgen: interrupted")):
            pytest.fail(f"Ctrl-C at {fraction:g} of the {start:.1f} s start: exit {run.returncode}, stderr:\n{stderr}")
        wait_for(lambda: no_solver_left(folder), 60, "the sweep's solvers to end")


@pytest.fixture(autouse=True)
def _release_waiting_solvers(tmp_path):
    """A failed test leaves no solver waiting."""
    yield
    for folder in [tmp_path, *tmp_path.iterdir()]:
        if folder.is_dir():
            (folder / "release").touch()
