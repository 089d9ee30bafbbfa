"""Shared pieces of the sweep tests: tiny random encounters, stand-in solvers, and one LocalCluster."""
from __future__ import annotations

import json
import os
import signal
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest

from modelgen.runner import BUNDLED_SOLVER

SMALL_SEEDS = (11, 14, 23, 27, 1, 6)  # random encounters of two or three vehicles


needs_solver = pytest.mark.skipif(not os.access(BUNDLED_SOLVER, os.X_OK),
                                  reason="solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)")


def stand_in_solver(folder: Path, body: str, name: str = "solver") -> Path:
    """A Python script that behaves like an AMPL solver: argv is ``stub -AMPL key=value ...``;
    it writes its pid into ``folder/pids/`` first."""
    (folder / "pids").mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(f"#!{sys.executable}\nimport os, signal, sys, time\n"
                    f"open(os.path.join({str(folder / 'pids')!r}, str(os.getpid())), 'w').close()\n"
                    + textwrap.dedent(body))
    path.chmod(0o755)
    return path


def slow_solver(folder: Path, seconds: float) -> Path:
    """The bundled driver, started ``seconds`` late."""
    return stand_in_solver(folder, f"time.sleep({seconds})\nos.execv({str(BUNDLED_SOLVER)!r}, "
                                   f"[{str(BUNDLED_SOLVER)!r}] + sys.argv[1:])\n", "slow")


def first_solves_others_wait(folder: Path) -> Path:
    """The bundled driver for the first case that starts; every other one waits, writing nothing,
    until ``folder/release`` exists (a solver left running when its sweep ends would stay)."""
    return stand_in_solver(folder, f"""
        try:
            os.close(os.open({str(folder / 'first')!r}, os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            while not os.path.exists({str(folder / 'release')!r}):
                time.sleep(0.05)
        os.execv({str(BUNDLED_SOLVER)!r}, [{str(BUNDLED_SOLVER)!r}] + sys.argv[1:])
    """, "waiting")


def sigint_default() -> None:
    """Before a sweep's exec: SIGINT's default action, which ``nohup ... &`` hands on as ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_for(condition, seconds: float, what: str):
    """``condition()`` once it is true, polled; the deadline only ends a test that would otherwise hang."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        found = condition()
        if found:
            return found
        time.sleep(0.05)
    pytest.fail(f"timed out after {seconds:g} s waiting for {what}")


def solver_pids(folder: Path) -> list[int]:
    return [int(p.name) for p in (folder / "pids").iterdir()] if (folder / "pids").exists() else []


def alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def generator_spec(folder: Path, seeds: tuple[int, ...], name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(f'[generator]\nkind = "random"\nseeds = {json.dumps(list(seeds))}\n')
    return path


def journal(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "sweep.jsonl").read_text().splitlines()]


@pytest.fixture(scope="session")
def cluster():
    """A LocalCluster of two workers, shared by the tests that pass its address as ``scheduler``."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                      silence_logs=40) as local:
        yield local
