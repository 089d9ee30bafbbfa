"""The AMPL ``.sol`` format: what a solver sends back (message, options, duals, primals, status, suffixes).

Two layouts exist and :func:`read_sol` tells them apart by the first bytes:

* text: message lines, an empty line, ``Options``, the option count and values, four counts
  (constraints, duals returned, variables, primals returned), the duals, the primals, a line
  ``objno <i> <solve_result_num>`` and then ``suffix`` blocks;
* binary, which AMPL-library solvers write for a binary ``.nl``: the same items in Fortran-style
  records (a 32-bit byte count, the bytes, the count again), in the writer's native byte order.

Quirks of the AMPL Solver Library's writer that are honoured here: when the second AMPL option is
3, the option count is written 2 too high and one real, ``vbtol``, follows the four counts; an
empty line inside the message is written as a single space, so the first truly empty line ends the
message; in the binary layout the ``Options`` record's byte count leaves out the eight bytes of
``vbtol``; ``objno`` numbers the objectives from 0.

Values are in ``.nl`` order (the solver's numbering), not in a model's order; mapping them back is
the caller's job (see :mod:`modelgen.solvers`).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modelgen.errors import SolFormatError

SUFFIX_TARGETS = ("var", "con", "obj", "problem")
KIND_REAL = 4
_BINARY_MAGIC = b"binary"
_SUFFIX_ID = b"\nSuffix\n"
_INT = 4
_SPECIAL_TEXT = {"inf": "Infinity", "-inf": "-Infinity", "nan": "NaN"}


@dataclass(frozen=True)
class Suffix:
    """One suffix block: the nonzero values of a named suffix on variables, constraints, objectives or the problem.

    ``kind`` is AMPL's bit field: bits 0-1 the target (0 var, 1 con, 2 obj, 3 problem), bit 2 real
    values (else integer).  ``index`` holds the 0-based ``.nl`` indices of the listed values.
    """

    name: str
    kind: int
    index: np.ndarray
    values: np.ndarray
    table: str | None = None

    @property
    def target(self) -> str:
        """``var``, ``con``, ``obj`` or ``problem``."""
        return SUFFIX_TARGETS[self.kind & 3]

    @property
    def real(self) -> bool:
        """True when the values are reals, False when they are integers."""
        return bool(self.kind & KIND_REAL)

    def dense(self, n: int) -> np.ndarray:
        """The suffix as a length-``n`` array, zero where the solver listed no value."""
        out = np.zeros(n, dtype=np.float64 if self.real else np.int64)
        out[self.index] = self.values
        return out


@dataclass
class SolFile:
    """Everything a ``.sol`` file holds, in ``.nl`` order.

    ``objno`` is the 0-based objective the solver used; ``objno`` and ``solve_result_num`` are None
    when the file has no ``objno`` line (a solver that ignored bit 1 of the ``.nl`` header's flags).
    ``suffixes`` maps ``(target, name)`` to a :class:`Suffix`, e.g. ``("var", "ipopt_zU_out")``.
    ``trailer`` keeps any text after the suffix blocks that is not a suffix block.
    """

    message: str
    options: list[int]
    n_cons: int
    n_duals: int
    n_vars: int
    n_primals: int
    duals: np.ndarray
    primals: np.ndarray
    objno: int | None = None
    solve_result_num: int | None = None
    suffixes: dict[tuple[str, str], Suffix] = field(default_factory=dict)
    vbtol: float | None = None
    binary: bool = False
    trailer: str = ""

    def suffix(self, name: str, target: str = "var") -> Suffix | None:
        """The suffix ``name`` on ``target`` (``var``, ``con``, ``obj``, ``problem``), or None."""
        return self.suffixes.get((target, name))


def read_sol(path: str | Path) -> SolFile:
    """Read a text or binary ``.sol`` file; errors name the file, the line or byte offset and the problem."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SolFormatError(str(path), "open", exc.strerror or str(exc)) from exc
    return parse_sol(data, str(path))


def parse_sol(data: bytes, path: str = "<sol>") -> SolFile:
    """Parse the bytes of a ``.sol`` file; ``path`` only labels error messages."""
    if not data:
        raise SolFormatError(path, "line 1", "the file is empty (the solver stopped before writing its result?)")
    if _is_binary(data):
        return _BinaryReader(data, path).read()
    return _TextReader(data.decode("utf-8", errors="replace"), path).read()


def _is_binary(data: bytes) -> bool:
    """A binary .sol starts with a 6-byte record holding the word ``binary``."""
    return data[4:10] == _BINARY_MAGIC and data[:4] in (struct.pack("<i", 6), struct.pack(">i", 6))


def _options_need_vbtol(options: list[int]) -> bool:
    """The AMPL Solver Library appends ``vbtol`` to the counts when the second option is 3."""
    return len(options) >= 2 and options[1] == 3


def _check_counts(counts: list[int], fail) -> None:
    """Duals and primals are returned either all or none; anything else is a damaged file."""
    n_cons, n_duals, n_vars, n_primals = counts
    if min(counts) < 0:
        raise fail(f"negative count in {counts}")
    if n_duals not in (0, n_cons):
        raise fail(f"{n_duals} duals returned for {n_cons} constraints (must be 0 or {n_cons})")
    if n_primals not in (0, n_vars):
        raise fail(f"{n_primals} primal values returned for {n_vars} variables (must be 0 or {n_vars})")


def _check_suffix_index(suffix: Suffix, counts: list[int], fail) -> None:
    """Suffix indices must be non-negative and, on variables and constraints, point at existing ones."""
    if not suffix.index.size:
        return
    if suffix.index.min() < 0:
        raise fail(f"suffix {suffix.name!r} has a negative index {suffix.index.min()}")
    limit = {"var": counts[2], "con": counts[0]}.get(suffix.target)
    if limit is not None and suffix.index.max() >= limit:
        raise fail(f"suffix {suffix.name!r} has index {suffix.index.max()}, but there are only {limit} {suffix.target}s")


class _TextReader:
    """A cursor over the lines of a text ``.sol`` that reports problems with line numbers."""

    def __init__(self, text: str, path: str):
        self.lines = text.splitlines()
        self.i = 0
        self.path = path

    def error(self, problem: str, line: int | None = None) -> SolFormatError:
        return SolFormatError(self.path, f"line {self.i + 1 if line is None else line}", problem)

    def next(self, what: str) -> str:
        if self.i >= len(self.lines):
            raise self.error(f"the file ends where {what} was expected (truncated .sol?)")
        self.i += 1
        return self.lines[self.i - 1]

    def int(self, what: str) -> int:
        text = self.next(what)
        try:
            return int(text.strip())
        except ValueError:
            raise self.error(f"expected {what} (an integer), found {text!r}", self.i) from None

    def block(self, n: int, what: str) -> list[str]:
        if self.i + n > len(self.lines):
            got = len(self.lines) - self.i
            raise self.error(f"the file ends after {got} of {n} {what} (truncated .sol?)", len(self.lines) + 1)
        self.i += n
        return self.lines[self.i - n:self.i]

    def floats(self, n: int, what: str) -> np.ndarray:
        start = self.i
        lines = self.block(n, what)
        try:
            return np.array(lines, dtype=np.float64).reshape(n)
        except ValueError:
            bad = next(k for k, s in enumerate(lines) if not _is_float(s))
            raise self.error(f"expected one of the {what} (a number), found {lines[bad]!r}", start + bad + 1) from None

    def read(self) -> SolFile:
        message = self.message()
        options, vbtol, counts = self.options()
        _check_counts(counts, self.error)
        duals = self.floats(counts[1], "dual values")
        primals = self.floats(counts[3], "primal values")
        objno, code = self.objno()
        suffixes, trailer = self.suffixes(counts)
        return SolFile(message, options, *counts, duals, primals, objno, code, suffixes, vbtol, False, trailer)

    def message(self) -> str:
        end = next((k for k, line in enumerate(self.lines) if line.strip() == "Options"), None)
        if end is None:
            raise self.error("no 'Options' line: the file is truncated, or the solver was run without -AMPL "
                             "(modelgen reads .sol files that carry AMPL options and counts)", len(self.lines) + 1)
        self.i = end + 1
        return "\n".join(line.rstrip() for line in self.lines[:end]).strip("\n")

    def options(self) -> tuple[list[int], float | None, list[int]]:
        n = self.int("the number of AMPL options")
        options = [self.int("an AMPL option value") for _ in range(min(n, 2))]
        vbtol = _options_need_vbtol(options)
        options += [self.int("an AMPL option value") for _ in range(n - (2 if vbtol else 0) - len(options))]
        names = ("the number of constraints", "the number of duals", "the number of variables", "the number of primals")
        counts = [self.int(name) for name in names]
        return options, (self.floats(1, "vbtol value")[0] if vbtol else None), counts

    def objno(self) -> tuple[int | None, int | None]:
        while self.i < len(self.lines) and not self.lines[self.i].strip():
            self.i += 1
        if self.i >= len(self.lines):
            return None, None
        words = self.lines[self.i].split()
        if words[0] != "objno":
            raise self.error(f"expected 'objno <i> <solve_result_num>' after the primal values, found {self.lines[self.i]!r}")
        self.i += 1
        try:
            numbers = [int(w) for w in words[1:]]
        except ValueError:
            raise self.error(f"'objno' line holds a non-integer: {self.lines[self.i - 1]!r}", self.i) from None
        if len(numbers) not in (1, 2):
            raise self.error(f"'objno' line must hold one or two integers: {self.lines[self.i - 1]!r}", self.i)
        return numbers[0], (numbers[1] if len(numbers) == 2 else None)

    def suffixes(self, counts: list[int]) -> tuple[dict[tuple[str, str], Suffix], str]:
        suffixes: dict[tuple[str, str], Suffix] = {}
        while self.i < len(self.lines):
            words = self.lines[self.i].split()
            if not words:
                self.i += 1
                continue
            if words[0] != "suffix":
                return suffixes, "\n".join(self.lines[self.i:]) + "\n"
            suffix = self.suffix(words)
            _check_suffix_index(suffix, counts, self.error)
            suffixes[suffix.target, suffix.name] = suffix
        return suffixes, ""

    def suffix(self, words: list[str]) -> Suffix:
        self.i += 1
        try:
            kind, n, namelen, tablen, tablines = (int(w) for w in words[1:6])
        except ValueError:
            raise self.error(f"suffix header must be 'suffix kind n namelen tablen tablines': {' '.join(words)!r}", self.i) from None
        name = self.next("the suffix name")[: max(namelen - 1, 0)]
        table = "\n".join(self.block(tablines, "suffix table lines")) if tablen else None
        start = self.i
        rows = [line.split() for line in self.block(n, f"values of suffix {name!r}")]
        convert, dtype = (float, np.float64) if kind & KIND_REAL else (int, np.int64)
        bad = next((k for k, row in enumerate(rows) if not _is_suffix_row(row, convert)), None)
        if bad is not None:
            raise self.error(f"suffix {name!r}: expected 'index value', found {' '.join(rows[bad])!r}", start + bad + 1)
        pairs = np.array(rows, dtype=str).reshape(n, 2)
        return Suffix(name, kind, pairs[:, 0].astype(np.int64), pairs[:, 1].astype(dtype), table)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _is_suffix_row(row: list[str], convert) -> bool:
    if len(row) != 2:
        return False
    try:
        int(row[0]), convert(row[1])
    except ValueError:
        return False
    return True


class _BinaryReader:
    """A cursor over the records of a binary ``.sol`` that reports problems with byte offsets."""

    def __init__(self, data: bytes, path: str):
        self.data = data
        self.path = path
        self.pos = 0
        self.order = "<" if data[:4] == struct.pack("<i", 6) else ">"

    def error(self, problem: str, at: int | None = None) -> SolFormatError:
        return SolFormatError(self.path, f"byte {self.pos if at is None else at}", problem)

    def take(self, nbytes: int, what: str) -> bytes:
        if self.pos + nbytes > len(self.data):
            raise self.error(f"the file ends inside {what} (truncated .sol?)")
        self.pos += nbytes
        return self.data[self.pos - nbytes:self.pos]

    def ints(self, n: int, what: str) -> list[int]:
        return list(struct.unpack(f"{self.order}{n}i", self.take(_INT * n, what)))

    def double(self, what: str) -> float:
        return struct.unpack(f"{self.order}d", self.take(8, what))[0]

    def close(self, length: int, start: int, what: str) -> None:
        end = self.ints(1, f"the end of {what}")[0]
        if end != length:
            raise self.error(f"{what} starting at byte {start} ends with length {end}, expected {length}", self.pos - _INT)

    def record(self, what: str) -> bytes:
        start = self.pos
        length = self.ints(1, what)[0]
        if length < 0:
            raise self.error(f"{what} has a negative length {length}", start)
        payload = self.take(length, what)
        self.close(length, start, what)
        return payload

    def at_end(self) -> bool:
        return self.pos >= len(self.data)

    def read(self) -> SolFile:
        self.record("the 'binary' record")
        message = self.message()
        options, vbtol, counts = self.options()
        _check_counts(counts, self.error)
        duals = self.doubles(counts[1], "the duals record")
        primals = self.doubles(counts[3], "the primals record")
        objno, code = self.objno()
        suffixes = self.suffixes(counts)
        return SolFile(message, options, *counts, duals, primals, objno, code, suffixes, vbtol, True)

    def message(self) -> str:
        parts = []
        while payload := self.record("a message record"):
            parts.append(payload.decode("utf-8", errors="replace").rstrip("\n"))
        return "\n".join(parts)

    def options(self) -> tuple[list[int], float | None, list[int]]:
        start = self.pos
        length = self.ints(1, "the Options record")[0]
        if self.take(7, "the Options record") != b"Options":
            raise self.error("expected the 'Options' record after the message", start)
        n = self.ints(1, "the number of AMPL options")[0]
        if n < 0:
            raise self.error(f"negative number of AMPL options {n}", self.pos - _INT)
        options = self.ints(min(n, 2), "the AMPL options")
        vbtol = _options_need_vbtol(options)
        options += self.ints(n - (2 if vbtol else 0) - len(options), "the AMPL options")
        counts = self.ints(4, "the counts")
        value = self.double("vbtol") if vbtol else None
        self.close(length, start, "the Options record")
        return options, value, counts

    def doubles(self, n: int, what: str) -> np.ndarray:
        start = self.pos
        payload = self.record(what)
        if len(payload) != 8 * n:
            raise self.error(f"{what} holds {len(payload)} bytes, expected {8 * n} for {n} values", start)
        return np.frombuffer(payload, dtype=f"{self.order}f8").astype(np.float64)

    def objno(self) -> tuple[int | None, int | None]:
        if self.at_end():
            return None, None
        start = self.pos
        payload = self.record("the objno record")
        if len(payload) not in (_INT, 2 * _INT):
            raise self.error(f"the objno record holds {len(payload)} bytes, expected 4 or 8", start)
        numbers = struct.unpack(f"{self.order}{len(payload) // _INT}i", payload)
        return numbers[0], (numbers[1] if len(numbers) == 2 else None)

    def suffixes(self, counts: list[int]) -> dict[tuple[str, str], Suffix]:
        suffixes: dict[tuple[str, str], Suffix] = {}
        while not self.at_end():
            start = self.pos
            suffix = self.suffix(self.record("a suffix record"), start)
            _check_suffix_index(suffix, counts, lambda problem: self.error(problem, start))
            suffixes[suffix.target, suffix.name] = suffix
        return suffixes

    def suffix(self, payload: bytes, start: int) -> Suffix:
        head = len(_SUFFIX_ID) + 4 * _INT
        if payload[:len(_SUFFIX_ID)] != _SUFFIX_ID or len(payload) < head:
            raise self.error("a record after the objno record is not a suffix record", start)
        kind, n, namelen, tablen = struct.unpack(f"{self.order}4i", payload[len(_SUFFIX_ID):head])
        name = payload[head:head + namelen].rstrip(b"\0").decode("utf-8", errors="replace")
        table_bytes = payload[head + namelen:head + namelen + tablen].rstrip(b"\0")
        body = payload[head + namelen + tablen:]
        value_type = f"{self.order}f8" if kind & KIND_REAL else f"{self.order}i4"
        pairs = np.dtype([("i", f"{self.order}i4"), ("v", value_type)])
        if len(body) != n * pairs.itemsize:
            raise self.error(f"suffix {name!r} holds {len(body)} value bytes, expected {n * pairs.itemsize}", start)
        rows = np.frombuffer(body, dtype=pairs)
        dtype = np.float64 if kind & KIND_REAL else np.int64
        table = table_bytes.decode("utf-8", errors="replace") if tablen else None
        return Suffix(name, kind, rows["i"].astype(np.int64), rows["v"].astype(dtype), table)


def write_sol(path: str | Path, sol: SolFile, binary: bool | None = None, byteorder: str = "=") -> Path:
    """Write ``sol`` as a ``.sol`` file the way the AMPL Solver Library lays it out; returns the path.

    ``binary`` defaults to ``sol.binary``; ``byteorder`` (``=``, ``<`` or ``>``) applies to the
    binary layout.  Used for round trips and for fake solvers in tests.
    """
    if (sol.vbtol is not None) != _options_need_vbtol(sol.options):
        raise ValueError("vbtol must be given exactly when the second AMPL option is 3")
    path = Path(path)
    use_binary = sol.binary if binary is None else binary
    path.write_bytes(_binary_bytes(sol, byteorder) if use_binary else _text(sol).encode("utf-8"))
    return path


def _format_real(value: float) -> str:
    """Shortest text that reads back to the same double, with AMPL's spelling of infinities and NaN."""
    text = repr(float(value))
    return _SPECIAL_TEXT.get(text, text)


def _text(sol: SolFile) -> str:
    lines = [line or " " for line in sol.message.split("\n")] if sol.message else []
    lines += ["", "Options", str(len(sol.options) + (2 if sol.vbtol is not None else 0))]
    lines += [str(v) for v in sol.options]
    lines += [str(v) for v in (sol.n_cons, sol.n_duals, sol.n_vars, sol.n_primals)]
    if sol.vbtol is not None:
        lines.append(_format_real(sol.vbtol))
    lines += map(_format_real, np.asarray(sol.duals, dtype=np.float64).tolist())
    lines += map(_format_real, np.asarray(sol.primals, dtype=np.float64).tolist())
    if sol.objno is not None:
        lines.append(" ".join(str(v) for v in ("objno", sol.objno, sol.solve_result_num) if v is not None))
    for suffix in sol.suffixes.values():
        lines += [_suffix_header(suffix), suffix.name] + ([suffix.table] if suffix.table else [])
        fmt = _format_real if suffix.real else str
        lines += [f"{i} {fmt(v)}" for i, v in zip(suffix.index.tolist(), suffix.values.tolist())]
    return "\n".join(lines) + "\n" + sol.trailer


def _suffix_header(suffix: Suffix) -> str:
    """``suffix kind n namelen tablen tablines``; the two lengths count a terminating NUL, as in C."""
    tablen, tablines = (len(suffix.table) + 1, suffix.table.count("\n") + 1) if suffix.table else (0, 0)
    return f"suffix {suffix.kind} {suffix.index.size} {len(suffix.name) + 1} {tablen} {tablines}"


def _binary_bytes(sol: SolFile, order: str) -> bytes:
    def record(payload: bytes) -> bytes:
        mark = struct.pack(f"{order}i", len(payload))
        return mark + payload + mark

    def ints(*values: int) -> bytes:
        return struct.pack(f"{order}{len(values)}i", *values)

    counts = (sol.n_cons, sol.n_duals, sol.n_vars, sol.n_primals)
    n_written = len(sol.options) + (2 if sol.vbtol is not None else 0)
    options = b"Options" + ints(n_written, *sol.options, *counts)
    mark = struct.pack(f"{order}i", len(options))
    vbtol = struct.pack(f"{order}d", sol.vbtol) if sol.vbtol is not None else b""
    parts = [record(_BINARY_MAGIC)]
    if sol.message:
        parts.append(record(sol.message.encode("utf-8")))
    parts += [record(b""), mark + options + vbtol + mark]
    parts.append(record(np.asarray(sol.duals, dtype=f"{order}f8").tobytes()))
    parts.append(record(np.asarray(sol.primals, dtype=f"{order}f8").tobytes()))
    if sol.objno is not None:
        parts.append(record(ints(sol.objno) if sol.solve_result_num is None else ints(sol.objno, sol.solve_result_num)))
    for suffix in sol.suffixes.values():
        name = suffix.name.encode("utf-8") + b"\0"
        table = suffix.table.encode("utf-8") + b"\0" if suffix.table else b""
        pairs = np.empty(suffix.index.size, dtype=[("i", f"{order}i4"), ("v", f"{order}f8" if suffix.real else f"{order}i4")])
        pairs["i"], pairs["v"] = suffix.index, suffix.values
        head = _SUFFIX_ID + ints(suffix.kind, suffix.index.size, len(name), len(table))
        parts.append(record(head + name + table + pairs.tobytes()))
    return b"".join(parts)
