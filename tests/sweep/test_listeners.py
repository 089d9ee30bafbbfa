"""Nothing a sweep opens listens beyond 127.0.0.1: its scheduler (and its HTTP server), nannies, workers and,
when asked for, its dashboard."""
from __future__ import annotations

import re
import subprocess
import sys
import urllib.request
from pathlib import Path

import psutil
import pytest
from conftest import first_solves_others_wait, generator_spec, needs_solver, sigint_default, solver_pids, wait_for

pytestmark = needs_solver
REPO = Path(__file__).resolve().parents[2]
LOOPBACK = {"127.0.0.1", "::1"}


def listening(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every listening TCP socket of ``pid`` and its descendants (from /proc/net/tcp*)."""
    found = set()
    for process in [psutil.Process(pid), *psutil.Process(pid).children(recursive=True)]:
        try:
            found |= {(c.laddr.ip, c.laddr.port) for c in process.net_connections(kind="inet")
                      if c.status == psutil.CONN_LISTEN}
        except psutil.NoSuchProcess:
            continue
    return found


@pytest.mark.parametrize("dashboard", [False, True], ids=["no-dashboard", "dashboard"])
def test_everything_a_sweep_opens_listens_on_loopback_only(tmp_path, dashboard):
    spec, out = generator_spec(tmp_path, (11, 14, 23)), tmp_path / "out"
    run = subprocess.Popen([sys.executable, "-m", "modelgen", "sweep", str(spec), "--out", str(out), "--workers", "2",
                            "--no-progress", "--solver", str(first_solves_others_wait(tmp_path)),
                            *(["--dashboard"] if dashboard else [])],
                           cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           preexec_fn=sigint_default)
    try:
        link = None
        if dashboard:
            first = run.stderr.readline()
            link = re.search(r"dashboard is at (http://\S+)", first)
            assert link, first
        # the cluster is up, one case solved and another waiting in its solver
        wait_for(lambda: run.poll() is not None or len(solver_pids(tmp_path)) >= 2, 180, "a waiting solver")
        assert run.poll() is None, run.communicate()
        sockets = listening(run.pid)
        if link:
            with urllib.request.urlopen(link.group(1), timeout=60) as answer:
                assert answer.status == 200
    finally:
        (tmp_path / "release").touch()
    _, stderr = run.communicate(timeout=180)
    assert run.returncode == 0, stderr
    # scheduler, its HTTP server, and a nanny and a worker for each of the two workers
    assert len(sockets) >= 6 and {address for address, _ in sockets} <= LOOPBACK, sockets
    if link:
        port = int(re.search(r":(\d+)/", link.group(1)).group(1))
        assert ("127.0.0.1", port) in sockets
    assert "Port 8787 is already in use" not in stderr
