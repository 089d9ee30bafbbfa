"""The solver's live progress in ``modelgen solve``: Ipopt's iteration lines parsed from a real log, the
progress line rewritten in place on a terminal (a pseudo-terminal here), plain lines in a pipe, and no
output line over 200 characters at 100 vehicles."""
from __future__ import annotations

import fcntl
import io
import json
import os
import pty
import re
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

from modelgen.cli.progress import SolveConsole
from modelgen.ipopt_log import Iteration, IterationStream, parse_iteration
from modelgen.scenarios.generators import crossing

REPO = Path(__file__).resolve().parents[2]
DRIVER = REPO / "solver_bin" / "bin" / "ipopt"
COLUMNS = 100
LONGEST_LINE = 200
PROGRESS = re.compile(r"^  iteration (\d+)r?  objective \S+  inf_pr \S+  inf_du \S+  \d+\.\d s$")

pytestmark = pytest.mark.skipif(not DRIVER.exists(), reason="solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)")


def write_crossing(folder: Path, vehicles: int) -> Path:
    path = folder / f"crossing_{vehicles}.json"
    path.write_text(json.dumps(crossing(vehicles, seed=0)))
    return path


def solve_command(scenario: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "modelgen", "solve", str(scenario), "--out", str(out), *extra]


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    """A crossing of 10 solved through the command line: its output folder."""
    folder = tmp_path_factory.mktemp("progress")
    out = folder / "out"
    subprocess.run(solve_command(write_crossing(folder, 10), out, "--no-plots"), check=True,
                   stdout=subprocess.DEVNULL, timeout=600)
    return out


def test_every_iteration_line_of_a_real_log_is_parsed(solved):
    log = (solved / "crossing_10_s0.log").read_text()
    lines = log.splitlines()
    iterations = [parse_iteration(line) for line in lines]
    found = [it for it in iterations if it is not None]
    total = int(re.search(r"^Number of Iterations\.*:\s*(\d+)", log, re.M).group(1))
    assert [it.number for it in found] == list(range(total + 1))
    table = [line for line in lines if re.match(r"^\s*\d+r?\s+[-+]?\d", line)]
    assert len(table) == len(found)
    for line, it in zip(table, found):
        columns = line.split()
        assert it.objective == float(columns[1])
        assert (it.primal_infeasibility, it.dual_infeasibility) == (float(columns[2]), float(columns[3]))
        assert it.primal_step_length == float(columns[8].rstrip("fFhHkKnNRwsStTr"))
    assert all(parse_iteration(line) is None for line in lines if line.lstrip().startswith(("iter", "Number", "EXIT")))


def test_restoration_and_line_search_marks():
    line = "  41r 1.2345678e+03 3.10e-01 9.90e+02   0.5 0.00e+00    -  0.00e+00 1.00e+00R  1"
    assert parse_iteration(line) == Iteration(41, True, 1234.5678, 0.31, 990.0, 0.5, 0.0, 0.0, 1.0)
    assert parse_iteration("   7 -4.0e+00 1.00e-02 3.00e-01  -1.7 2.50e-01  -2.0 5.00e-01 1.00e+00f  2").objective == -4.0
    assert parse_iteration("iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls") is None
    assert parse_iteration("Number of Iterations....: 31") is None


def test_the_stream_reports_each_iteration_however_the_text_is_cut(solved):
    log = (solved / "crossing_10_s0.log").read_text()
    expected = [it for it in map(parse_iteration, log.splitlines()) if it is not None]
    for size in (1, 7, 4096):
        seen: list[Iteration] = []
        echo = io.StringIO()
        stream = IterationStream(seen.append, echo)
        for start in range(0, len(log), size):
            stream.write(log[start:start + size])
        assert seen == expected
        assert echo.getvalue() == log


def test_progress_lines_in_a_pipe(tmp_path):
    """Off a terminal, with an interval of 0, every iteration gets a plain line, and none a carriage return."""
    out = tmp_path / "out"
    run = subprocess.run(solve_command(write_crossing(tmp_path, 10), out, "--no-plots", "--progress-interval", "0"),
                         capture_output=True, text=True, check=True, timeout=600)
    assert "\r" not in run.stdout
    rounds = json.loads((out / "results.json").read_text())["rounds"]
    shown: list[list[int]] = []
    for line in run.stdout.splitlines():
        if re.match(r"^\[\d+\] write ", line):
            shown.append([])
        elif line.startswith("  iteration"):
            shown[-1].append(int(PROGRESS.match(line).group(1)))
    assert len(shown) == len(rounds) and all(entry["attempts"] == 1 for entry in rounds)
    assert shown == [list(range(entry["iterations"] + 1)) for entry in rounds]


def run_in_terminal(command: list[str], columns: int) -> str:
    """The command's output on a pseudo-terminal ``columns`` wide, as the terminal received it."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, columns, 0, 0))
    try:
        process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave)
    finally:
        os.close(slave)
    received = b""
    with os.fdopen(master, "rb", buffering=0) as stream:
        while True:
            try:
                chunk = stream.read(65536)
            except OSError:  # the terminal's other side closed: the command has ended
                break
            if not chunk:
                break
            received += chunk
    assert process.wait(timeout=600) == 0
    return received.decode().replace("\r\n", "\n")


def test_progress_line_in_place_on_a_terminal(tmp_path):
    """On a terminal the progress line is rewritten with carriage returns, fits the width, and is wiped
    before each stage line: what stays on the screen is the stage lines alone."""
    out = tmp_path / "out"
    text = run_in_terminal(solve_command(write_crossing(tmp_path, 10), out, "--no-plots"), COLUMNS)
    rounds = json.loads((out / "results.json").read_text())["rounds"]
    pieces = [piece for line in text.split("\n") for piece in line.split("\r")]
    progress = [piece.rstrip() for piece in pieces if piece.startswith("  iteration")]
    assert len(progress) >= len(rounds)
    assert all(PROGRESS.match(piece) for piece in progress)
    assert max(len(piece) for piece in pieces if piece.startswith("  iteration") or not piece.strip()) < COLUMNS
    screen = [line.split("\r")[-1] for line in text.split("\n")]
    assert not any(line.startswith("  iteration") for line in screen)
    assert sum(bool(re.match(r"^\[\d+\] solve ", line)) for line in screen) == len(rounds)


def test_a_stage_line_and_the_end_wipe_the_progress_line():
    stream = io.StringIO()
    console = SolveConsole(stream, interactive=True)
    console.iteration(Iteration(3, False, 1.5, 2e-3, 4e-2, -1.0, 0.5, 1.0, 1.0))
    console.stage("solve", "done", 0.25)
    drawn, wiped = stream.getvalue().split("\r")[1:3]
    assert drawn.startswith("  iteration 3  objective 1.50000e+00  inf_pr 2.00e-03  inf_du 4.00e-02  ")
    assert PROGRESS.match(drawn) and wiped == " " * len(drawn)
    assert stream.getvalue().endswith("\r[1] solve    done (0.250 s)\n")
    console.iteration(Iteration(4, True, 1.5, 2e-3, 4e-2, -1.0, 0.5, 1.0, 1.0))
    console.close()
    *_, drawn, wiped, after = stream.getvalue().split("\r")
    assert drawn.startswith("  iteration 4r  ") and wiped == " " * len(drawn) and after == ""


def test_no_output_line_over_200_characters_at_100_vehicles(tmp_path):
    """Crossing traffic of 100: the initial and read lines give the range and its vehicles; results.json
    keeps every vehicle's value."""
    out = tmp_path / "out"
    run = subprocess.run(solve_command(write_crossing(tmp_path, 100), out, "--progress-interval", "0"),
                         capture_output=True, text=True, check=True, timeout=1200)
    lines = (run.stdout + run.stderr).splitlines()
    assert max(len(line) for line in lines) <= LONGEST_LINE, max(lines, key=len)
    result = json.loads((out / "results.json").read_text())
    assert len(result["initial_durations"]) == len(result["finishing_times"]) == 100
    finish = result["finishing_times"]
    first, last = min(finish, key=finish.get), max(finish, key=finish.get)
    read = [line for line in lines if re.match(r"^\[\d+\] read ", line)][-1]
    assert f"{finish[first]:.3f} to {finish[last]:.3f} s over 100 vehicles (first {first}, last {last})" in read
    durations = result["initial_durations"]
    shortest, longest = min(durations, key=durations.get), max(durations, key=durations.get)
    initial = next(line for line in lines if re.match(r"^\[\d+\] initial ", line))
    assert f"(shortest {shortest}, longest {longest})" in initial
    assert run.stderr == ""
