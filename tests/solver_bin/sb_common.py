"""Helpers for the C++ driver tests (paths, running the driver, reading its .sol files).  Kept out of
conftest.py so that test modules import them by a name no other test folder uses.

The .sol reader here is deliberately separate from modelgen.sol so that the driver's output format is
checked against an independent reading of the layout (see solver_bin/README.md)."""
from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SOLVER_DIR = REPO / "solver_bin"
CORPUS = REPO / ".." / "shared" / "nl-corpus"
FIXTURES = HERE / "fixtures"
sys.path.insert(0, str(HERE))

QUIET = ("sb=yes", "print_level=0")


def corpus_path(entry: dict) -> Path:
    return CORPUS / entry.get("dir", ".") / entry["name"]


@dataclass
class Sol:
    message: str
    options: list[int]
    ncon: int
    nvar: int
    duals: list[float]
    primals: list[float]
    objno: int
    solve_result_num: int
    binary: bool
    suffixes: dict[str, tuple[int, dict[int, float]]] = field(default_factory=dict)   # name -> (kind, {index: value})

    def suffix_values(self, name: str, n: int) -> list[float]:
        """The suffix as n values (0 where it lists none, all 0 when the .sol has no such suffix)."""
        out = [0.0] * n
        for i, v in self.suffixes.get(name, (0, {}))[1].items():
            out[i] = v
        return out


SUFFIX_REAL = 4


def _binary_suffix(payload: bytes) -> tuple[str, int, dict[int, float]]:
    """A suffix record: b"\\nSuffix\\n", int32 kind, n, namelen, tablen, the name (with NUL), the table, n pairs."""
    assert payload[:8] == b"\nSuffix\n", payload[:8]
    kind, n, namelen, tablen = struct.unpack_from("<4i", payload, 8)
    name = payload[24:24 + namelen].rstrip(b"\0").decode()
    pos = 24 + namelen + tablen
    fmt = "<id" if kind & SUFFIX_REAL else "<ii"
    size = struct.calcsize(fmt)
    assert len(payload) == pos + n * size, "suffix record length"
    values = dict(struct.unpack_from(fmt, payload, pos + k * size) for k in range(n))
    return name, kind, values


def _text_suffixes(lines: list[str]) -> dict[str, tuple[int, dict[int, float]]]:
    """The blocks after the objno line: 'suffix kind n namelen tablen tablines', the name, the table, n pairs."""
    out = {}
    k = 0
    while k < len(lines) and lines[k]:
        words = lines[k].split()
        assert words[0] == "suffix", lines[k]
        kind, n, namelen, tablen, tablines = (int(w) for w in words[1:6])
        name = lines[k + 1]
        assert namelen == len(name) + 1, "namelen counts the terminating NUL"
        k += 2 + tablines
        conv = float if kind & SUFFIX_REAL else int
        out[name] = (kind, {int(a): conv(b) for a, b in (ln.split() for ln in lines[k:k + n])})
        k += n
    return out


def read_sol(path: Path) -> Sol:
    data = Path(path).read_bytes()
    if data[:4] == struct.pack("<i", 6) and data[4:10] == b"binary":
        pos = 14
        recs = []
        while pos < len(data):
            (ln,) = struct.unpack_from("<i", data, pos)
            payload = data[pos + 4: pos + 4 + ln]
            (ln2,) = struct.unpack_from("<i", data, pos + 4 + ln)
            assert ln == ln2, "binary .sol record lengths disagree"
            recs.append(payload)
            pos += 8 + ln
        k = 0
        msg = []
        while recs[k]:
            msg.append(recs[k].decode())
            k += 1
        k += 1
        opt = recs[k]
        assert opt[:7] == b"Options"
        ints = struct.unpack_from(f"<{(len(opt) - 7) // 4}i", opt, 7)
        nopt = ints[0]
        options = list(ints[1:1 + nopt])
        ncon, nd, nvar, npr = ints[1 + nopt:5 + nopt]
        duals = list(struct.unpack(f"<{nd}d", recs[k + 1]))
        primals = list(struct.unpack(f"<{npr}d", recs[k + 2]))
        objno, code = struct.unpack("<ii", recs[k + 3])
        suffixes = {name: (kind, values) for name, kind, values in map(_binary_suffix, recs[k + 4:])}
        return Sol("\n".join(msg), options, ncon, nvar, duals, primals, objno, code, True, suffixes)
    lines = data.decode().split("\n")
    k = 0
    msg = []
    while lines[k] != "":
        msg.append(lines[k])
        k += 1
    k += 1
    assert lines[k] == "Options", lines[k]
    nopt = int(lines[k + 1])
    options = [int(v) for v in lines[k + 2:k + 2 + nopt]]
    k += 2 + nopt
    ncon, nd, nvar, npr = (int(v) for v in lines[k:k + 4])
    k += 4
    duals = [float(v) for v in lines[k:k + nd]]
    k += nd
    primals = [float(v) for v in lines[k:k + npr]]
    k += npr
    parts = lines[k].split()
    assert parts[0] == "objno"
    return Sol("\n".join(msg), options, ncon, nvar, duals, primals, int(parts[1]), int(parts[2]), False,
               _text_suffixes(lines[k + 1:]))


def run(driver: Path, nl, *args, env=None, timeout=300, cwd=None) -> subprocess.CompletedProcess:
    e = dict(os.environ)
    e.pop("ipopt_options", None)
    if env:
        e.update(env)
    return subprocess.run([str(driver), str(nl), *args], capture_output=True, text=True, timeout=timeout, errors="replace",
                          env=e, cwd=cwd)


def solve(driver: Path, nl: Path, tmp_path: Path, *opts, timeout=300) -> tuple[dict, Sol]:
    """Copies nl into tmp_path, solves it quietly, returns (stats, sol).  stats is {} for a run stopped by
    max_wall_time or a signal outside Ipopt's callbacks (the watchdog ends it without writing them)."""
    local = tmp_path / Path(nl).name
    if not local.exists():
        shutil.copyfile(nl, local)
    stats = local.with_suffix(".stats.json")
    stats.unlink(missing_ok=True)
    r = run(driver, local, "-AMPL", *QUIET, *opts, f"--stats={stats}", timeout=timeout)
    assert r.returncode == 0, f"driver failed on {nl}: {r.stderr}"
    sol = read_sol(local.with_suffix(".sol"))
    if not stats.exists():
        assert sol.solve_result_num in (402, 403), f"no stats written for {nl}: {sol.message}"
        return {}, sol
    return json.loads(stats.read_text()), sol


# Ipopt options that make hs071 take tens of thousands of short iterations (mu falls by 0.01 % a step,
# never acceptable): a solve that is still iterating whenever a test sends it a signal.
SLOW_SOLVE = ("max_iter=100000000", "mu_strategy=monotone", "mu_init=1e4", "mu_linear_decrease_factor=0.9999",
              "mu_superlinear_decrease_power=1.0001", "mu_allow_fast_monotone_decrease=no", "acceptable_iter=0")


def signal_after(cmd: list[str], delay: float, sig: int, env=None, timeout: float = 60,
                 after_line: str | None = None) -> tuple[float, str, str, int]:
    """Runs cmd, sends it sig after delay seconds (it must still be running), waits for it to end.
    With ``after_line`` (a regular expression) the delay counts from the first line of stdout that
    matches it, so that the signal lands in a phase however fast the machine runs the ones before.
    Returns (seconds from the signal to the end, stdout, stderr, exit status)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace",
                            env=env)
    try:
        before = _lines_until(proc, after_line) if after_line else ""
        time.sleep(delay)
        assert proc.poll() is None, f"ended before the signal: {proc.communicate()}"
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=timeout)
        return time.monotonic() - t0, before + out, err, proc.returncode
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def _lines_until(proc: subprocess.Popen, pattern: str) -> str:
    """The lines of proc's stdout up to and including the first one that matches ``pattern``."""
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if re.search(pattern, line):
            return "".join(seen)
    raise AssertionError(f"ended before a line matching {pattern!r}: {''.join(seen)}{proc.communicate()}")


def eval_at_x0(driver: Path, nl) -> dict:
    r = run(driver, nl, "-AMPL", "--eval-only")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def strip_comments(src: Path, dst: Path) -> Path:
    """CasADi's import_nl cannot read '#' comments: cut them (text files only)."""
    data = src.read_bytes()
    if data[:1] == b"b":
        # binary: only the ten header lines are text
        lines = data.split(b"\n", 10)
        head = [ln.split(b"#")[0].rstrip() for ln in lines[:10]]
        dst.write_bytes(b"\n".join(head) + b"\n" + lines[10])
        return dst
    out = []
    for ln in data.decode().split("\n"):
        cut = ln.find("#")
        out.append(ln[:cut].rstrip() if cut >= 0 else ln)
    dst.write_text("\n".join(out))
    return dst
