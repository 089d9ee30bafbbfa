"""The same file, the same run: two solves of one file take the same iterations through the same
factors, with MUMPS in the driver's default ordering and with ldlt in each of its orderings.

The file is crossing traffic of 20 with every interval pair (the paper's setting), on which MUMPS'
automatic ordering (mumps_pivot_order=7) takes SCOTCH and ends with factors of different sizes from
run to run. Ipopt prints the size of MUMPS' factors (INFO(9), doubles) at print_level 6; the
solves stop after a few iterations, which is where the factors of every later one are decided."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sb_common import REPO, run

MUMPS_FACTOR = re.compile(r"^Number of doubles for MUMPS to hold factorization \(INFO\(9\)\) = (\d+)$", re.M)
MUMPS_ORDER = re.compile(r"^MUMPS used permuting_scaling \d+ and pivot_order (\d+)\.$", re.M)
ITERATIONS = re.compile(r"^Number of Iterations\.*: (\d+)$", re.M)
# an iteration row of Ipopt's table: number, objective, inf_pr, inf_du, lg(mu), ||d||, lg(rg), alpha_du, alpha_pr, ls
TABLE_ROW = re.compile(r"^\s*\d+r?\s+[-+]?\d\.\d+e[-+]\d+\s.*$", re.M)
SUMMARY = re.compile(r"^ldlt summary: .*factor_entries=(\d+) factor_flops=(\S+) .*ordering=(\w+) kernel=(\w+)$", re.M)


@pytest.fixture(scope="module")
def crossing_20_all_pairs(tmp_path_factory) -> Path:
    """crossing traffic of 20 (seed 0) with every interval pair, written by `modelgen solve --paper`."""
    from modelgen.scenarios.generators import generate

    folder = tmp_path_factory.mktemp("crossing_20")
    scenario = folder / "crossing_20.json"
    scenario.write_text(json.dumps(generate("crossing", n=20, seed=0)))
    out = folder / "out"
    r = subprocess.run([sys.executable, "-m", "modelgen", "solve", str(scenario), "--paper", "--out", str(out),
                        "--no-plots", "--option", "max_iter=0"], capture_output=True, text=True, cwd=REPO, timeout=600)
    nl = out / "crossing_20_s0.nl"
    assert nl.exists(), r.stdout + r.stderr
    return nl


def test_mumps_default_order_gives_the_same_factors_every_run(driver, crossing_20_all_pairs, tmp_path):
    runs = []
    for k in range(2):
        r = run(driver, crossing_20_all_pairs, "linear_solver=mumps", "max_iter=2", "print_level=6", "sb=yes",
                "-o", str(tmp_path / f"run{k}.sol"), timeout=600)
        assert r.returncode == 0, r.stderr
        runs.append(r.stdout)
    # AMF, the driver's default, and not MUMPS' automatic choice
    assert {MUMPS_ORDER.findall(out)[0] for out in runs} == {"2"}
    sizes = [MUMPS_FACTOR.findall(out) for out in runs]
    assert sizes[0] and sizes[0] == sizes[1]
    assert ITERATIONS.findall(runs[0]) == ITERATIONS.findall(runs[1]) == ["2"]
    assert TABLE_ROW.findall(runs[0]) == TABLE_ROW.findall(runs[1])


def test_an_explicit_mumps_order_is_kept(driver, crossing_20_all_pairs, tmp_path):
    r = run(driver, crossing_20_all_pairs, "linear_solver=mumps", "mumps_pivot_order=0", "max_iter=0",
            "print_level=6", "sb=yes", "-o", str(tmp_path / "amd.sol"), timeout=600)
    assert r.returncode == 0, r.stderr
    assert MUMPS_ORDER.findall(r.stdout) == ["0"]


@pytest.mark.parametrize("ordering", ["amd", "metis"])
def test_ldlt_orders_give_the_same_run_every_time(driver, crossing_20_all_pairs, tmp_path, ordering):
    runs = []
    for k in range(2):
        r = run(driver, crossing_20_all_pairs, "linear_solver=ldlt", f"ldlt_ordering={ordering}", "max_iter=5", "sb=yes",
                "-o", str(tmp_path / f"run{k}.sol"), timeout=600)
        assert r.returncode == 0, r.stderr
        runs.append(r.stdout)
    summaries = [SUMMARY.findall(out) for out in runs]
    assert summaries[0] and summaries[0] == summaries[1]
    assert summaries[0][0][2] == ordering
    assert TABLE_ROW.findall(runs[0]) == TABLE_ROW.findall(runs[1])
    assert len(TABLE_ROW.findall(runs[0])) == 6


@pytest.mark.parametrize("ordering", ["amd", "metis"])
def test_ldlt_on_two_threads_takes_the_run_of_one(driver, crossing_20_all_pairs, tmp_path, ordering):
    """``ldlt_threads=2`` changes who computes each entry of the factor, not how: the same
    iterations, digit for digit, as on one thread."""
    runs, threads = [], []
    for k in (1, 2):
        stats = tmp_path / f"threads{k}.json"
        r = run(driver, crossing_20_all_pairs, "linear_solver=ldlt", f"ldlt_ordering={ordering}", f"ldlt_threads={k}",
                "max_iter=5", "sb=yes", "-o", str(tmp_path / f"threads{k}.sol"), f"--stats={stats}", timeout=600)
        assert r.returncode == 0, r.stderr
        runs.append(r.stdout)
        threads.append(json.loads(stats.read_text())["ldlt_threads"])
    assert threads == [1, 2]
    assert SUMMARY.findall(runs[0]) == SUMMARY.findall(runs[1])
    assert TABLE_ROW.findall(runs[0]) == TABLE_ROW.findall(runs[1])
    assert len(TABLE_ROW.findall(runs[0])) == 6
