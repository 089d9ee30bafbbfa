"""What a user reads: a damaged .nl's bytes escaped in ``show``'s message, what a missing goal needs, and the
terminal Table I with its longest label in its column and the default setting's "extra" explained."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from modelgen.errors import ScenarioError
from modelgen.report import table1
from modelgen.trajectory.scenario import parse

REPO = Path(__file__).resolve().parents[1]
HEADER_TAIL = b" 1 0 1 0 0\n 0 1\n 0 0\n 0 1 0\n 0 0 0 1\n 0 0 0 0 0\n 0 1\n 0 0\n 0 0 0 0 0\n"


@pytest.mark.parametrize("content", [
    b"\x7fELF\x02\x01\x1b[31m\xff\xfe\n" + b"\x00\x01\x02\n" * 12,   # not an .nl at all
    b"b3 1 1 0\n" + HEADER_TAIL + b"\xff\xfe\x1b[31m\x00" * 8,      # binary body of garbage
    b"g3 1 1 0\n" + HEADER_TAIL + b"\xff\xfe\x1b]0;title\x07\n" * 4,  # text body of garbage
], ids=["elf", "binary", "text"])
def test_show_escapes_a_damaged_files_bytes(tmp_path, content):
    path = tmp_path / "damaged.nl"
    path.write_bytes(content)
    run = subprocess.run([sys.executable, "-m", "modelgen", "show", str(path)], cwd=REPO, capture_output=True,
                         timeout=120)
    assert run.returncode == 2 and run.stdout == b""
    message = run.stderr.decode("ascii")   # no raw byte reached it
    assert message.startswith(f"modelgen: {path}: ") and message.count("\n") == 1
    assert all(" " <= c <= "~" for c in message.rstrip("\n")), message


def test_a_missing_goal_says_what_a_goal_is():
    raw = {"name": "goalless", "vehicles": [
        {"model": "planar", "start": {"x": 0.0, "y": 0.0}, "goal": {"x": 100.0, "y": 0.0}, "duration": [10.0, 100.0]},
        {"model": "planar", "start": {"x": 0.0, "y": 50.0}, "duration": [10.0, 100.0]}]}
    with pytest.raises(ScenarioError) as info:
        parse(raw, "goalless.toml", "goalless")
    assert str(info.value) == ("goalless.toml: vehicles[1].goal: missing table: the goal state of a 'planar' vehicle, "
                               "at least its position, e.g. goal = {x = ..., y = ...} (states: x, y, vx, vy)")


def fake_case(label: str, extra: float) -> dict:
    """A case of Table I's summary as ``modelgen table1`` writes it, with made-up figures."""
    figures = {"status": "solved", "solver_time_s": 1.25, "pipeline_time_s": 2.5, "iterations": 30, "objective": 61.7,
               "finishing_times": {"a1": 19.2}, "min_separation_ratio": 1.0, "min_separation_ratio_poly": 0.995}
    default = {**{key: None for key in table1.DEFAULT_FIELDS}, **figures, "rounds": [1, 2],
               "pipeline_time_s": 2.5 + extra, "objective": 58.25}
    paper_case = next(case for case in table1.CASES if case.label == label)
    return table1.case_entry(paper_case, figures, default)


def test_the_terminal_table_fits_its_longest_label_and_explains_extra():
    labels = [case.label for case in table1.CASES]
    text = table1.terminal_table({"cases": [fake_case(labels[0], 0.75), fake_case(labels[-1], -1.5)]})
    longest = max(labels, key=len)
    rows = [line for line in text.splitlines() if line.startswith(longest)]
    assert len(rows) == 2   # the paper setting's row and the default setting's
    assert all(row[len(longest)] == " " for row in rows)
    assert rows[0].split()[len(longest.split())] == "solved"
    assert " 61.70 " in rows[0] and " 58.25 " in rows[1]   # each setting's objective
    assert " +0.750 " in text and " -1.500 " in text
    assert "extra s: the default setting's pipeline time minus the paper setting's; negative where it is faster" in text
