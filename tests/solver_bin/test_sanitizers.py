"""The reader and evaluator built with AddressSanitizer + UndefinedBehaviorSanitizer (clang) run on every
fixture, every corpus file and every malformed input; and a short libFuzzer run (solver_bin/fuzz/run.sh,
whose default is 120 s; 20 s here)."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from sb_common import CORPUS, FIXTURES, SOLVER_DIR
from malformed import cases

SAN_MARKERS = ("AddressSanitizer", "runtime error:", "LeakSanitizer", "UndefinedBehaviorSanitizer")


@pytest.fixture(scope="module")
def san_nlcheck(driver):
    r = subprocess.run(["bash", str(SOLVER_DIR / "setup.sh"), "--with-clang"], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr
    if shutil.which("clang++") is None:
        pytest.skip("clang++ not available")
    r = subprocess.run(["make", "-s", "-C", str(SOLVER_DIR), "sanitize"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    return SOLVER_DIR / "build-san" / "nlcheck"


def run_batch(exe, files):
    env = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"}
    r = subprocess.run([str(exe), *map(str, files)], capture_output=True, text=True, timeout=600, env=env,
                       errors="replace")
    assert r.returncode in (0, 2), f"status {r.returncode}: {r.stderr[-3000:]}"
    for m in SAN_MARKERS:
        assert m not in r.stderr, r.stderr[-3000:]
    return r


def test_sanitized_reader_on_fixtures_and_corpus(san_nlcheck):
    files = sorted(FIXTURES.glob("*.nl"))
    if CORPUS.is_dir():
        files += sorted(CORPUS.glob("*.nl")) + sorted((CORPUS / "binary").glob("*.nl")) + sorted((CORPUS / "extra").glob("*.nl"))
    r = run_batch(san_nlcheck, files)
    assert r.stdout.count('"file"') >= len(files) - 1   # only extra/small14 (non-smooth) is refused


def test_sanitized_reader_on_malformed_inputs(san_nlcheck, tmp_path):
    paths = []
    for k, c in enumerate(cases()):
        p = tmp_path / f"bad{k:04d}.nl"
        p.write_bytes(c.data)
        paths.append(p)
    for i in range(0, len(paths), 200):
        run_batch(san_nlcheck, paths[i:i + 200])


def test_libfuzzer_short_run(san_nlcheck):
    before = set((SOLVER_DIR / "fuzz").glob("crash-*"))
    r = subprocess.run(["bash", str(SOLVER_DIR / "fuzz" / "run.sh"), "20"], capture_output=True, text=True,
                       timeout=300, errors="replace")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "Done" in r.stdout or "Done" in r.stderr
    assert set((SOLVER_DIR / "fuzz").glob("crash-*")) == before


def test_sanitized_driver_end_to_end(san_nlcheck, tmp_path):
    """The whole driver (TNLP, options, .sol writers) under ASan + UBSan, on solves in both formats,
    maximisation, derivative checks, option errors and unreadable input."""
    import nlgen
    from problems import PROBLEMS
    exe = san_nlcheck.parent / "ipopt"
    assert exe.is_file()
    env = {"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1", "PATH": "/usr/bin:/bin"}
    runs = []
    for p in PROBLEMS[:8]:
        for name in (f"{p.name}.nl", f"{p.name}_bin.nl"):
            shutil.copyfile(FIXTURES / name, tmp_path / name)
            runs.append(([str(tmp_path / name), "-AMPL", "sb=yes", "print_level=0", "wantsol=6"], 0))
    for mx in (False, True):
        for binary in (False, True):
            f = tmp_path / f"cov{int(mx)}{int(binary)}.nl"
            nlgen.write(nlgen.coverage_spec(mx), f, binary=binary)
            runs.append(([str(f), "-AMPL", "sb=yes", "derivative_test=second-order", "max_iter=5"], 0))
    runs.append(([str(tmp_path / "hs001.nl"), "-AMPL", "no_such_option=1"], 1))
    runs.append(([str(tmp_path / "hs001.nl"), "-AMPL", "max_wall_time=1e-9", "sb=yes"], 0))
    (tmp_path / "bad.nl").write_bytes((FIXTURES / "hs071.nl").read_bytes()[:300])
    runs.append(([str(tmp_path / "bad.nl"), "-AMPL"], 2))
    runs.append(([str(tmp_path / "missing.nl"), "-AMPL"], 2))
    for args, want in runs:
        r = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=120, env=env, errors="replace")
        assert r.returncode == want, (args, r.returncode, r.stderr[-2000:])
        for m in SAN_MARKERS:
            assert m not in r.stderr, (args, r.stderr[-3000:])


def test_sanitized_driver_suffixes_and_stops(san_nlcheck, tmp_path):
    """The suffix reader and writer, the signal handler and the watchdog under ASan + UBSan: a warm start
    from S segments, SIGTERM during the iterations (Ipopt stops in its callback) and during a long set-up
    (the watchdog writes the .sol and ends the process), and max_wall_time during the set-up."""
    import signal
    import nlgen
    from sb_common import SLOW_SOLVE, read_sol, signal_after
    exe = str(san_nlcheck.parent / "ipopt")
    env = {"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1", "PATH": "/usr/bin:/bin"}
    quiet = ("-AMPL", "sb=yes", "print_level=0")

    def no_reports(stderr):
        for m in SAN_MARKERS:
            assert m not in stderr, stderr[-3000:]

    nl = tmp_path / "hs071.nl"
    shutil.copyfile(FIXTURES / "hs071.nl", nl)
    warm = tmp_path / "warm.nl"
    warm.write_text(nl.read_text() + "S4 1 ipopt_zL_in\n0 1.0878712\nS4 2 ipopt_zU_in\n1 -1e-8\n2 -2e-9\n")
    r = subprocess.run([exe, str(warm), *quiet, "warm_start_init_point=yes"], capture_output=True, text=True,
                       timeout=120, env=env, errors="replace")
    assert r.returncode == 0, r.stderr[-2000:]
    no_reports(r.stderr)
    sol = read_sol(warm.with_suffix(".sol"))
    assert sol.solve_result_num == 0 and {"ipopt_zL_out", "ipopt_zU_out"} <= set(sol.suffixes)

    after, _, err, status = signal_after([exe, str(nl), *quiet, *SLOW_SOLVE], 1.0, signal.SIGTERM, env=env)
    assert status == 0 and after < 2.0, err[-2000:]
    no_reports(err)
    assert read_sol(nl.with_suffix(".sol")).solve_result_num == 403

    dense = tmp_path / "dense.nl"
    nlgen.write_dense_square(dense, 1500)
    after, _, err, status = signal_after([exe, str(dense), *quiet], 0.3, signal.SIGTERM, env=env)
    assert status == 0 and after < 2.0, err[-2000:]
    no_reports(err)
    assert read_sol(dense.with_suffix(".sol")).solve_result_num == 403
    r = subprocess.run([exe, str(dense), *quiet, "max_wall_time=0.2"], capture_output=True, text=True, timeout=120,
                       env=env, errors="replace")
    assert r.returncode == 0, r.stderr[-2000:]
    no_reports(r.stderr)
    assert read_sol(dense.with_suffix(".sol")).solve_result_num == 402
