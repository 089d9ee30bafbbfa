"""Bad input: truncated or corrupt .nl files, headers that disagree with the body, unknown operators,
missing files.  Every one must give a one-line message naming the file and the line (text) or byte
offset (binary), a non-zero exit status, no crash, no hang and no .sol file."""
from __future__ import annotations

import re

import pytest

from sb_common import run
from malformed import cases

CASES = cases()
LOCATION = re.compile(r": (line \d+|offset \d+): ")


def test_enough_cases():
    assert len(CASES) > 300
    assert sum(c.name.count("-cut-before-") for c in CASES) > 60


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_malformed_input(driver, tmp_path, case):
    nl = tmp_path / "bad.nl"
    nl.write_bytes(case.data)
    r = run(driver, nl, "-AMPL", "sb=yes", "print_level=0", "max_iter=20", "max_wall_time=5", timeout=30)
    assert r.returncode in (0, 2), f"crash or unexpected status {r.returncode}: {r.stderr[-500:]}"
    if r.returncode == 2:
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1, r.stderr
        assert str(nl) in lines[0], lines[0]
        assert lines[0].isascii() and lines[0].isprintable(), lines[0]
        assert LOCATION.search(lines[0]) or "empty file" in lines[0], lines[0]
        assert not nl.with_suffix(".sol").exists(), "a .sol was written for unreadable input"
    else:
        assert not case.must_fail, f"accepted a malformed file: {r.stdout[-300:]}"
        assert nl.with_suffix(".sol").exists()


def test_missing_file(driver, tmp_path):
    r = run(driver, tmp_path / "nothere", "-AMPL")
    assert r.returncode == 2
    assert "nothere" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "nothere.sol").exists()


def test_directory_instead_of_file(driver, tmp_path):
    d = tmp_path / "dir.nl"
    d.mkdir()
    r = run(driver, d, "-AMPL")
    assert r.returncode == 2 and "dir.nl" in r.stderr
