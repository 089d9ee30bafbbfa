"""The ``modelgen`` command: a thin argparse front with one module per sub-command."""
from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
import threading
from collections.abc import Iterator

from ..errors import ModelgenError

SUBCOMMANDS = ("show", "example", "run", "sol", "solve", "table1", "sweep")


def build_parser() -> argparse.ArgumentParser:
    """The parser with every sub-command registered."""
    parser = argparse.ArgumentParser(prog="modelgen", description="AMPL-style models, .nl files and AMPL solvers from Python.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one sub-command; user errors print ``modelgen: <message>`` and exit 2, Ctrl-C one line and 130."""
    try:
        with ctrl_c_after_imports():
            parser = build_parser()
        args = parser.parse_args(argv)
        with _sigterm_as_exit():
            return int(args.func(args) or 0)
    except ModelgenError as error:
        print(f"modelgen: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("\nmodelgen: interrupted", file=sys.stderr)
        return 130


@contextlib.contextmanager
def ctrl_c_after_imports() -> Iterator[None]:
    """A Ctrl-C while modules load is held until they have, then raised: inside the import of an
    extension module it would come out as that module's ImportError (numpy's), with a traceback."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    pressed: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, _frame: pressed.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if pressed:
        raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_as_exit() -> Iterator[None]:
    """SIGTERM unwinds like Ctrl-C, so that a running solver is stopped on the way out (exit 143)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
