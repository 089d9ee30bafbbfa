"""A scheduler and two workers as processes of their own: a worker killed mid-sweep loses nothing."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import psutil
import pytest
from conftest import alive, generator_spec, journal, needs_solver, slow_solver, solver_pids, wait_for

from modelgen.sweep import run_sweep

pytestmark = needs_solver
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def processes(tmp_path):
    """``dask scheduler`` on a free port of 127.0.0.1 and two ``dask worker`` processes (with nannies)."""
    address_file = tmp_path / "scheduler.json"
    common = {"cwd": REPO, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    started = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                 "--port", "0", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
                                 "--scheduler-file", str(address_file)],
                                **common)]
    try:
        wait_for(lambda: address_file.exists() and address_file.stat().st_size, 60, "the scheduler")
        address = json.loads(address_file.read_text())["address"]
        started += [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                      "--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
                                     **common) for _ in range(2)]
        from distributed import Client

        with Client(address) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, started[1:]
    finally:
        for process in reversed(started):
            process.send_signal(signal.SIGTERM)
        for process in started:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


def test_a_killed_worker_is_replaced_its_solver_dies_and_every_case_ends_once(tmp_path, processes):
    address, nannies = processes
    solver = slow_solver(tmp_path, 0.5)
    out = tmp_path / "out"
    seeds = (11, 14, 23, 27)
    result = {}
    sweep = threading.Thread(target=lambda: result.update(summary=run_sweep(
        generator_spec(tmp_path, seeds), out, scheduler=address, timeout=60, solver=solver, profile="bundled",
        progress=False)))
    sweep.start()
    ours = {child.pid for nanny in nannies for child in psutil.Process(nanny.pid).children()}

    def a_running_solver() -> tuple[int, int] | None:
        for pid in solver_pids(tmp_path):
            with_parent = psutil.Process(pid).parent() if alive(pid) else None
            if with_parent is not None and with_parent.pid in ours:
                return pid, with_parent.pid
        return None

    solver_pid, worker_pid = wait_for(a_running_solver, 60, "a solver started by a worker")
    os.kill(worker_pid, signal.SIGKILL)
    wait_for(lambda: not alive(solver_pid), 5, "the dead worker's solver to die with it")
    sweep.join(timeout=120)
    assert not sweep.is_alive()
    records = journal(out)
    assert sorted(r["name"] for r in records) == sorted(f"random_{seed}" for seed in seeds)
    assert all(r["status"] == "solved" for r in records), [r["message"] for r in records]
    assert result["summary"].totals["succeeded"] == len(seeds)
    assert not any(alive(pid) for pid in solver_pids(tmp_path))
