"""Truncated and inflated headers: the reader checks the counts against what the body can hold before it
allocates, so every such file ends in one NLFormatError, fast and in little memory (as the C++ reader does).

The malformed inputs are the C++ driver's (``tests/solver_bin/malformed.py``); they are read in a
subprocess under an address-space limit that measures the time of each read, tracemalloc's peak for
the inflated headers, and how much the resident set grew over all of them."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import modelgen as mg
from nl_test_models import hs071

REPO = Path(__file__).resolve().parents[2]
MEMORY_LIMIT = 1 << 30  # address space of the subprocess: a header taken at its word would need far more
PEAK_LIMIT = 100 * 1000 * 1000
SECONDS_LIMIT = 1.0
# Cases the Python reader may accept: random bit flips, extra words after a segment key (the reader
# ignores them), and integer variables where header line 7 fits (the reader supports them).
ACCEPTED_SUFFIXES = ("-trailing-junk", "-integer-vars")
# Cases whose peak memory is traced: the inflated counts and a body cut right after the header.
TRACED = ("-n+1", "-m+1", "-nobj+1", "-n-huge", "-nzc+1", "-nzo+1", "-ncommon+1", "-cut-after-header")

WORKER = r"""
import json, resource, sys, time, tracemalloc
sys.path.insert(0, sys.argv[1])
from pathlib import Path
from malformed import cases
import modelgen as mg
TRACED = tuple(json.loads(sys.argv[3]))
path = Path(sys.argv[2])
all_cases = cases()
baseline = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
def read():
    try:
        mg.read_nl(path)
        return "read", ""
    except mg.NLFormatError as error:
        return "NLFormatError", str(error)
    except BaseException as error:
        return type(error).__name__, str(error)
for case in all_cases:
    path.write_bytes(case.data)
    start = time.perf_counter()
    outcome, message = read()
    seconds = time.perf_counter() - start
    peak = 0
    if case.name.endswith(TRACED):
        tracemalloc.start()
        read()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    print(json.dumps({"name": case.name, "must_fail": case.must_fail, "outcome": outcome,
                      "message": message, "seconds": seconds, "peak": peak}))
grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - baseline
print(json.dumps({"name": "resident memory growth", "grown": grown}))
"""


def _limited() -> None:
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def _run(args: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_limited, cwd=REPO, env=env)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory) -> list[dict]:
    nl = tmp_path_factory.mktemp("malformed") / "bad.nl"
    run = _run(["-c", WORKER, str(REPO / "tests" / "solver_bin"), str(nl), json.dumps(TRACED)])
    assert run.returncode == 0, run.stderr[-2000:]
    return [json.loads(line) for line in run.stdout.splitlines()]


@pytest.fixture(scope="module")
def cases_read(outcomes) -> list[dict]:
    return [o for o in outcomes if "outcome" in o]


def test_the_drivers_malformed_cases_are_all_read(cases_read):
    assert len(cases_read) > 300
    assert sum("-cut-" in o["name"] for o in cases_read) > 60
    traced = [o for o in cases_read if o["name"].endswith(TRACED)]
    assert len(traced) > 40 and all(o["peak"] > 0 for o in traced)   # every traced case was measured
    assert any(o["name"].endswith("-n-huge") for o in cases_read)


def test_every_malformed_case_is_one_clean_error(cases_read):
    wrong = [o for o in cases_read
             if o["outcome"] not in ("NLFormatError", "read")
             or (o["outcome"] == "read" and o["must_fail"] and not o["name"].endswith(ACCEPTED_SUFFIXES))]
    assert not wrong, wrong[:5]
    for o in cases_read:
        if o["outcome"] == "NLFormatError":
            assert "\n" not in o["message"] and o["message"].isprintable(), o
            assert "bad.nl: " in o["message"] and (": line " in o["message"] or ": offset " in o["message"]), o


def test_truncated_and_inflated_headers_fail_fast_in_little_memory(outcomes, cases_read):
    inflated = ("-n+1", "-m+1", "-nobj+1", "-n-huge", "-nzc+1", "-nzo+1", "-ncommon+1", "-m-negative")
    checked = [o for o in cases_read if "-cut-" in o["name"] or o["name"].endswith(inflated)]
    assert len(checked) > 100
    assert all(o["outcome"] == "NLFormatError" for o in checked), [o for o in checked if o["outcome"] != "NLFormatError"][:5]
    slow = [o for o in cases_read if o["seconds"] > SECONDS_LIMIT or o["peak"] > PEAK_LIMIT]
    assert not slow, slow[:5]
    assert outcomes[-1]["grown"] < PEAK_LIMIT, outcomes[-1]
    huge = [o for o in cases_read if o["name"].endswith("-n-huge")]
    assert all("2000000000 variables, more than the" in o["message"] for o in huge), huge


def _inflated(tmp_path: Path, binary: bool, line: int, numbers: str, keep_body: bool = False) -> Path:
    """A written hs071 with header line ``line`` replaced, and its body dropped unless ``keep_body``."""
    path = mg.write_nl(hs071()[0], tmp_path / f"hs071_{int(binary)}", binary=binary, names=False).nl_path
    lines = path.read_bytes().split(b"\n", 10)
    lines[line - 1] = numbers.encode()
    if not keep_body:
        lines[10] = b""
    out = tmp_path / f"inflated_{int(binary)}_{line}.nl"
    out.write_bytes(b"\n".join(lines))
    return out


@pytest.mark.parametrize("binary", [False, True])
def test_two_billion_variables_over_an_empty_body(tmp_path, binary):
    path = _inflated(tmp_path, binary, 2, " 2000000000 2 1 0 1")
    with pytest.raises(mg.NLFormatError) as error:
        mg.read_nl(path)
    assert str(error.value) == f"{path}: line 2: header: 2000000000 variables, more than the 0-byte body can hold"


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("line,numbers,problem", [
    (2, " 2000000000 2 1 0 1", "line 2: header: 2000000000 variables, more than the"),
    (2, " 4 2000000000 1 0 1", "line 2: header: 2000000000 constraints, more than the"),
    (2, " 4 2 2000000000 0 1", "line 2: header: 2000000000 objectives, more than the"),
    (8, " 2000000000 4", "line 8: header: 2000000000 Jacobian nonzeros, more than the"),
    (8, " 8 2000000000", "line 8: header: 2000000000 gradient nonzeros, more than the"),
    (10, " 0 0 0 0 2000000000", "line 10: header: 2000000000 defined variables, more than the"),
])
def test_inflated_counts_over_a_real_body(tmp_path, binary, line, numbers, problem):
    path = _inflated(tmp_path, binary, line, numbers, keep_body=True)
    with pytest.raises(mg.NLFormatError) as error:
        mg.read_nl(path)
    assert str(error.value).startswith(f"{path}: {problem}")


@pytest.mark.parametrize("binary", [False, True])
def test_counts_that_fit_alone_but_not_together(tmp_path, binary):
    body = len(_inflated(tmp_path, binary, 2, " 4 2 1 0 1", keep_body=True).read_bytes().split(b"\n", 10)[10])
    path = _inflated(tmp_path, binary, 2, f" {body // 2 + 1} {body // 12 + 1} 1 0 1", keep_body=True)
    with pytest.raises(mg.NLFormatError, match=f"line 2: header: the counts need at least .* the body has {body}$"):
        mg.read_nl(path)


@pytest.mark.parametrize("line,numbers,problem", [
    (2, " 4 2 1 3 1", "line 2: header: 3 ranges and 1 equalities in 2 constraints"),
    (3, " 3 1", "line 3: header: more nonlinear constraints"),
    (5, " 4 5 4", "line 5: header: nonlinear variables 4 5 4 do not fit 4 variables"),
    (7, " 3 2 0 0 0", "line 7: header: the discrete variables do not fit"),
    (7, " 0 0 0 1 0", "line 7: header: the discrete variables do not fit"),
    (6, " 0 1 0 1", "line 6: header: imported functions are not supported"),
    (2, " 4 2 1 0 -1", "line 2: negative counts (n_eqns)"),
    (10, " 1 0 0 0 0", "defined variables and 0 logical constraints, the body holds 0 and 0"),
])
def test_contradictory_counts(tmp_path, line, numbers, problem):
    path = _inflated(tmp_path, False, line, numbers, keep_body=True)
    with pytest.raises(mg.NLFormatError, match=problem.replace("(", r"\(").replace(")", r"\)")):
        mg.read_nl(path)


def test_show_prints_one_line_and_exits_2(tmp_path):
    path = _inflated(tmp_path, False, 2, " 2000000000 2 1 0 1")
    run = _run(["-m", "modelgen", "show", str(path)], timeout=60)
    assert run.returncode == 2
    assert run.stdout == ""
    assert run.stderr.splitlines() == [f"modelgen: {path}: line 2: header: 2000000000 variables, more than the 0-byte body can hold"]
