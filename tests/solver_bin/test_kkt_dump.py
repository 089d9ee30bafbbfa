"""KKT dumps (``kkt_dump``), ldlt's summary line, and bin/kktfactor on a dump: the file layout of
solver_bin/README.md read independently here, the inertia against numpy, and the line's fields
against ``--stats``."""
from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from sb_common import FIXTURES, SOLVER_DIR, run

# the format documented in solver_bin/README.md ("ldlt summary")
SUMMARY = re.compile(
    r"^ldlt summary: factorizations=(?P<factorizations>\d+) singular=(?P<singular>\d+) orders=(?P<orders>\d+) "
    r"symbolic_s=(?P<symbolic_s>\S+) numeric_s=(?P<numeric_s>\S+) solves=(?P<solves>\d+) solve_s=(?P<solve_s>\S+) "
    r"factor_entries=(?P<factor_entries>\d+) factor_flops=(?P<factor_flops>\S+) total_flops=(?P<total_flops>\S+) "
    r"ordering=(?P<ordering>amd|metis) kernel=(?P<kernel>simplicial|supernodal)$", re.M)


def read_dump(path: Path) -> dict:
    """A KKT dump as the README lays it out: header, then rows, columns and values."""
    data = path.read_bytes()
    assert data[:8] == b"KKTLT01\n"
    n, constraints, factorization, nz = struct.unpack_from("<iiqq", data, 8)
    assert len(data) == 32 + 16 * nz
    rows = np.frombuffer(data, "<i4", nz, 32)
    cols = np.frombuffer(data, "<i4", nz, 32 + 4 * nz)
    vals = np.frombuffer(data, "<f8", nz, 32 + 8 * nz)
    return {"n": n, "constraints": constraints, "factorization": factorization, "rows": rows, "cols": cols,
            "vals": vals}


def dense(d: dict) -> np.ndarray:
    a = np.zeros((d["n"], d["n"]))
    np.add.at(a, (d["rows"], d["cols"]), d["vals"])
    return a + np.tril(a, -1).T


@pytest.fixture()
def hs071(tmp_path: Path) -> Path:
    local = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", local)
    return local


def test_dumps_hold_the_kkt_matrices_ipopt_factorizes(driver, hs071, tmp_path):
    prefix = tmp_path / "kkt" / "hs071"
    prefix.parent.mkdir()
    r = run(driver, hs071, "linear_solver=ldlt", f"kkt_dump={prefix}", "kkt_dump_at=1,3", "sb=yes")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in prefix.parent.iterdir()) == ["hs071-1.kkt", "hs071-3.kkt"]
    first = read_dump(prefix.parent / "hs071-1.kkt")
    # hs071: 4 variables, an inequality (one slack) and an equality
    assert (first["n"], first["constraints"], first["factorization"]) == (7, 2, 1)
    assert (first["rows"] >= first["cols"]).all() and first["cols"].min() >= 0 and first["rows"].max() < 7
    eigenvalues = np.linalg.eigvalsh(dense(first))
    assert (eigenvalues < 0).sum() == first["constraints"]
    assert read_dump(prefix.parent / "hs071-3.kkt")["factorization"] == 3


def test_an_existing_dump_is_kept(driver, hs071, tmp_path):
    prefix = tmp_path / "p"
    path = tmp_path / "p-1.kkt"
    path.write_bytes(b"earlier")
    r = run(driver, hs071, "linear_solver=ldlt", f"kkt_dump={prefix}", "sb=yes")
    assert r.returncode == 0
    assert path.read_bytes() == b"earlier"
    assert f"kkt_dump: {path} exists; it is kept" in r.stderr
    assert not (tmp_path / "p-1.kkt.tmp").exists()


@pytest.mark.parametrize("words, message", [
    (["linear_solver=ldlt", "kkt_dump=/nonexistent-folder/p"], "kkt_dump needs a file prefix in an existing folder"),
    (["kkt_dump=p"], "kkt_dump needs linear_solver=ldlt"),
    (["linear_solver=ldlt", "kkt_dump=p", "kkt_dump_at=0"], "kkt_dump_at must list factorization numbers"),
    (["linear_solver=ldlt", "kkt_dump=p", "kkt_dump_at=1,x"], "kkt_dump_at must list factorization numbers"),
])
def test_bad_dump_options_stop_before_solving(driver, hs071, words, message):
    r = run(driver, hs071, *words, cwd=hs071.parent)
    assert r.returncode == 1
    assert message in r.stderr
    assert not hs071.with_suffix(".sol").exists()


def test_summary_line_matches_stats(driver, hs071, tmp_path):
    stats = tmp_path / "stats.json"
    r = run(driver, hs071, "linear_solver=ldlt", "sb=yes", f"--stats={stats}")
    assert r.returncode == 0, r.stderr
    found = SUMMARY.findall(r.stdout)
    assert len(found) == 1, r.stdout
    line = SUMMARY.search(r.stdout).groupdict()
    s = json.loads(stats.read_text())
    assert int(line["factorizations"]) == s["ldlt_factorizations"] >= s["iterations"]
    assert int(line["factor_entries"]) == s["ldlt_factor_entries"] > 0
    assert float(line["factor_flops"]) == pytest.approx(s["ldlt_factor_flops"], rel=1e-5)
    assert float(line["symbolic_s"]) + float(line["numeric_s"]) == pytest.approx(s["ldlt_factor_s"], rel=1e-3, abs=2e-6)
    assert line["ordering"] == s["ldlt_ordering"]
    # Ipopt's own lines are unchanged around it
    assert "Number of Iterations....: " in r.stdout
    quiet = run(driver, hs071, "linear_solver=ldlt", "print_level=0", "sb=yes")
    assert "ldlt summary" not in quiet.stdout


def _wheel_libraries() -> dict[str, str]:
    spral = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "lib" / "libspral.so"
    mkl = sorted((Path(sys.prefix) / "lib").glob("libmkl_rt.so*"))
    return {"SPRAL_LIBRARY": str(spral), "MKL_LIBRARY": str(mkl[0]) if mkl else "",
            "LD_LIBRARY_PATH": str(Path(sys.prefix) / "lib"), "MKL_THREADING_LAYER": "GNU",
            "MKL_INTERFACE_LAYER": "LP64", "OMP_CANCELLATION": "TRUE", "OMP_NUM_THREADS": "1"}


@pytest.mark.parametrize("solver, ordering", [("ldlt", "amd"), ("ldlt", "metis"), ("mumps", "amf"), ("mumps", "scotch"),
                                              ("spral", "metis"), ("spral", "amd"), ("pardiso", "metis")])
def test_kktfactor_finds_the_inertia_and_solves(driver, hs071, tmp_path, solver, ordering):
    prefix = tmp_path / "hs071"
    assert run(driver, hs071, "linear_solver=ldlt", f"kkt_dump={prefix}", "kkt_dump_at=2", "sb=yes").returncode == 0
    dump = tmp_path / "hs071-2.kkt"
    env = {**os.environ, **_wheel_libraries()}
    if solver == "spral" and not Path(env["SPRAL_LIBRARY"]).exists() or solver == "pardiso" and not env["MKL_LIBRARY"]:
        pytest.fail(f"{solver}'s wheel is missing: bash setup.sh installs the bench extras")
    r = subprocess.run([str(SOLVER_DIR / "bin" / "kktfactor"), str(dump), solver, ordering, "2"], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    found = json.loads(r.stdout)
    negatives = int((np.linalg.eigvalsh(dense(read_dump(dump))) < 0).sum())
    assert found["ok"] and found["negatives"] == negatives
    assert found["residual"] < 1e-8
    assert found["entries_l"] >= found["n"]


def test_kktfactor_names_a_bad_file(driver, tmp_path):
    bad = tmp_path / "bad.kkt"
    bad.write_bytes(b"KKTLT01\n" + struct.pack("<iiqq", 3, 1, 1, 5))
    r = subprocess.run([str(SOLVER_DIR / "bin" / "kktfactor"), str(bad), "ldlt", "amd"], capture_output=True, text=True)
    assert r.returncode == 2
    assert f"{bad}: header (n 3, nz 5) does not match the file size 32" in r.stderr
