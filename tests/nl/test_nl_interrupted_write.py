"""A write stopped by SIGTERM or Ctrl-C leaves no temporary file and the previous files as they were."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest

import modelgen as mg
from modelgen.nl.interruption import InterruptGuard

# Builds a model of 200,000 nonlinear rows (megabytes of text), then writes it when told to on stdin.
CHILD = r"""
import signal, sys
import modelgen as mg
stub, handler = sys.argv[1], sys.argv[2]
signal.signal(signal.SIGINT, signal.default_int_handler)   # as in a terminal, even when started under nohup
if handler == "own":
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(143))
m = mg.Model("big")
x = m.var("x", 200_000, lb=-1, ub=1, init=0.5)
m.subject_to("c", x[1:] * mg.sin(x[:-1]) + x[1:] ** 2 >= -1)
sys.stdin.readline()
mg.write_nl(m, stub)
print("written")
"""


def _small_model() -> mg.Model:
    m = mg.Model("big")
    x = m.var("x", 2, lb=0, ub=1)
    m.minimize(x[0] * x[1])
    return m


def _unblock_when_gone(child: subprocess.Popen, fifo: os.PathLike) -> None:
    """If the child ends without opening the FIFO, open it for writing so that our read ends."""
    child.wait()
    try:
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    except OSError:  # nobody is waiting on it, or it is gone
        pass


@pytest.mark.parametrize("signum, handler, status", [
    (signal.SIGTERM, "default", -signal.SIGTERM),
    (signal.SIGINT, "default", -signal.SIGINT),
    (signal.SIGTERM, "own", 143),
], ids=["SIGTERM", "SIGINT", "SIGTERM-own-handler"])
def test_a_signal_during_the_write_leaves_no_temporary_file(tmp_path, signum, handler, status):
    stub = tmp_path / "big"
    mg.write_nl(_small_model(), stub)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(stub), handler],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    # The writer's own temporary path, made a FIFO: the child blocks writing into it until we read,
    # so the signal arrives mid-write whatever the machine's speed.
    temporary = tmp_path / f".big.nl.{child.pid}.tmp"
    os.mkfifo(temporary)
    threading.Thread(target=_unblock_when_gone, args=(child, temporary), daemon=True).start()
    child.stdin.write(b"go\n")
    child.stdin.flush()
    with open(temporary, "rb") as fifo:
        assert fifo.read(1 << 16).startswith(b"g"), child.communicate()[1].decode()
        child.send_signal(signum)
        while fifo.read(1 << 16):  # drain what the child flushes while it unwinds
            pass
    out, err = child.communicate(timeout=300)
    assert child.returncode == status, err.decode()
    assert b"written" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(before)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_the_handlers_are_restored_after_a_write(tmp_path):
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    mg.write_nl(_small_model(), tmp_path / "m")
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_write_outside_the_main_thread_works(tmp_path):
    errors: list[BaseException] = []

    def write() -> None:
        try:
            mg.write_nl(_small_model(), tmp_path / "m")
        except BaseException as error:  # reported by the assertion below
            errors.append(error)

    thread = threading.Thread(target=write)
    thread.start()
    thread.join()
    assert not errors and (tmp_path / "m.nl").exists()


def test_a_signal_during_the_renames_is_raised_after_them():
    interactive = signal.signal(signal.SIGINT, signal.default_int_handler)   # nohup hands SIGINT on ignored
    guard = InterruptGuard()
    renamed = False
    try:
        guard.start()
        with pytest.raises(KeyboardInterrupt):
            with guard.deferred():
                signal.raise_signal(signal.SIGINT)
                renamed = True
    finally:
        guard.stop()
        restored = signal.getsignal(signal.SIGINT)
        signal.signal(signal.SIGINT, interactive)
    assert renamed
    assert restored is signal.default_int_handler


def test_a_handler_of_the_program_is_left_alone():
    def own(signum, frame):
        raise SystemExit(143)

    previous = signal.signal(signal.SIGTERM, own)
    try:
        guard = InterruptGuard()
        guard.start()
        assert signal.getsignal(signal.SIGTERM) is own
        guard.stop()
        assert signal.getsignal(signal.SIGTERM) is own
    finally:
        signal.signal(signal.SIGTERM, previous)
