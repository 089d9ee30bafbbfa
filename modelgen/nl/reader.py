"""Read any .nl file (ours, AMPL's, another tool's), text or binary, into a plain :class:`NLProblem`.

Expressions are kept as prefix trees of tuples: ``("n", value)``, ``("v", index)`` and
``("o", code, (args...))``, where indices ``>= n_vars`` name defined variables (``V`` segments).
Every error names the file, the line (text) or byte offset (binary) and the problem. Header
counts are checked against what the body can hold before anything is allocated, so a corrupt
header fails at once instead of exhausting memory.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np

from ..errors import NLFormatError
from ..sol import SUFFIX_TARGETS, Suffix
from .opcodes import BY_CODE, describe

Node = tuple
HEADER_FIELDS = (
    ("n_vars", "n_cons", "n_objs", "n_ranges", "n_eqns", "n_lcons"),
    ("nlc", "nlo", "n_cc", "n_nlcc", "n_ndcc", "n_nzlb"),
    ("nlnc", "lnc"),
    ("nlvc", "nlvo", "nlvb"),
    ("nwv", "nfunc", "arith", "flags"),
    ("nbv", "niv", "nlvbi", "nlvci", "nlvoi"),
    ("nzc", "nzo"),
    ("maxrownamelen", "maxcolnamelen"),
    ("comb", "comc", "como", "comc1", "como1"),
)
# The fewest body bytes one counted item takes in either format: a variable's bound code, a
# constraint's C segment and bound, an objective's O segment, a V segment, a "j coef" entry.
MINIMUM_BYTES = (("n_vars", "variables", 1), ("n_cons", "constraints", 6), ("n_objs", "objectives", 6),
                 ("n_defined", "defined variables", 6), ("nzc", "Jacobian nonzeros", 3),
                 ("nzo", "gradient nonzeros", 3))


@dataclass
class DefinedVar:
    """A ``V`` segment: ``linear`` (index, coefficient) terms plus ``expr``."""

    index: int
    linear: list[tuple[int, float]]
    expr: Node
    usage: int


@dataclass
class NLProblem:
    """Everything an .nl file says, in .nl order."""

    path: Path
    binary: bool
    options: list[int]
    header: dict[str, int]
    problem_name: str
    con_exprs: list[Node]
    obj_exprs: list[Node]
    obj_sense: np.ndarray
    defined: list[DefinedVar]
    x0: np.ndarray
    x0_given: np.ndarray
    duals0: dict[int, float]
    var_lb: np.ndarray
    var_ub: np.ndarray
    var_integer: np.ndarray  # bool, .nl order, from header line 7 and the ordering rules
    con_lb: np.ndarray
    con_ub: np.ndarray
    jacobian: list[dict[int, float]]
    gradients: list[dict[int, float]]
    column_counts: np.ndarray | None
    suffixes: dict[tuple[str, str], Suffix] = field(default_factory=dict)  # (target, name)
    logical: list[Node] = field(default_factory=list)
    segment_counts: dict[str, int] = field(default_factory=dict)

    @property
    def n_vars(self) -> int:
        return self.header["n_vars"]

    @property
    def n_cons(self) -> int:
        return self.header["n_cons"]

    @property
    def n_objs(self) -> int:
        return self.header["n_objs"]

    @property
    def var_binary(self) -> np.ndarray:
        """Integer variables whose bounds lie within [0, 1]."""
        return self.var_integer & (self.var_lb >= 0) & (self.var_ub <= 1)

    def suffix(self, name: str, target: str = "var") -> Suffix | None:
        """The suffix ``name`` on ``target`` (``var``, ``con``, ``obj``, ``problem``), or None."""
        return self.suffixes.get((target, name))


class _Text:
    """Line cursor over a text .nl body: comments stripped, line numbers kept for errors."""

    def __init__(self, path: Path, lines: list[str], start: int):
        self.path, self.lines, self.pos = path, lines, start

    def where(self) -> str:
        return f"line {min(self.pos, len(self.lines)) + 1}"

    def fail(self, problem: str) -> NLFormatError:
        return NLFormatError(str(self.path), self.where(), problem)

    def at_end(self) -> bool:
        while self.pos < len(self.lines) and not self.lines[self.pos].split("#", 1)[0].strip():
            self.pos += 1
        return self.pos >= len(self.lines)

    def line(self) -> list[str]:
        if self.at_end():
            raise self.fail("unexpected end of file")
        text = self.lines[self.pos].split("#", 1)[0].split()
        self.pos += 1
        return text

    def key(self) -> tuple[str, list[str]]:
        words = self.line()
        first = words[0]
        return first[0], ([first[1:]] if len(first) > 1 else []) + words[1:]

    def ints(self, words: list[str], count: int, what: str) -> list[int]:
        if len(words) < count:
            raise self.at(-1, f"{what}: expected {count} integers, found {len(words)}")
        try:
            return [int(w) for w in words[:count]]
        except ValueError:
            raise self.at(-1, f"{what}: expected integers, found {' '.join(words)!r}") from None

    def at(self, delta: int, problem: str) -> NLFormatError:
        return NLFormatError(str(self.path), f"line {self.pos + delta + 1}", problem)

    def number(self, word: str) -> float:
        try:
            value = float(word)
        except ValueError:
            raise self.at(-1, f"expected a number, found {word!r}") from None
        if value != value:
            raise self.at(-1, "NaN is not allowed in an .nl file")
        return value

    def expression(self, n_refs: int) -> Node:
        def token() -> tuple[str, str]:
            words = self.line()
            if not words:
                raise self.at(-1, "empty expression line")
            return words[0][0], words[0][1:] or (words[1] if len(words) > 1 else "")
        return _parse_prefix(token, self.fail_prev, self.number, n_refs)

    def fail_prev(self, problem: str) -> NLFormatError:
        return self.at(-1, problem)

    def pairs(self, count: int, what: str, value: type = float) -> list[tuple[int, float]]:
        out = []
        for _ in range(count):
            words = self.line()
            if len(words) < 2:
                raise self.at(-1, f"{what}: expected 'index value', found {' '.join(words)!r}")
            out.append((self.ints(words, 1, what)[0], self.ints(words[1:], 1, what)[0] if value is int else self.number(words[1])))
        return out

    def bound(self, what: str) -> tuple[int, list[float]]:
        words = self.line()
        code = self.ints(words, 1, what)[0]
        need = {0: 2, 1: 1, 2: 1, 3: 0, 4: 1, 5: 2}.get(code)
        if need is None:
            raise self.at(-1, f"{what}: unknown bound code {code}")
        if len(words) < need + 1:
            raise self.at(-1, f"{what}: bound code {code} needs {need} values")
        return code, [self.number(w) for w in words[1:need + 1]]


class _Binary:
    """Byte cursor over a binary .nl body (little-endian, as announced by the header)."""

    def __init__(self, path: Path, data: bytes, start: int):
        self.path, self.data, self.pos = path, data, start

    def where(self) -> str:
        return f"offset {self.pos}"

    def fail(self, problem: str) -> NLFormatError:
        return NLFormatError(str(self.path), self.where(), problem)

    def fail_prev(self, problem: str) -> NLFormatError:
        return self.fail(problem)

    def at_end(self) -> bool:
        return self.pos >= len(self.data)

    def take(self, fmt: str) -> Any:
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.data):
            raise self.fail("unexpected end of file")
        value = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return value if len(value) > 1 else value[0]

    def char(self) -> str:
        return chr(self.take("<B"))

    def key(self) -> tuple[str, list[str]]:
        return self.char(), []

    def expression(self, n_refs: int) -> Node:
        def token() -> tuple[str, Union[int, float, str]]:
            kind = self.char()
            if kind == "o":
                return kind, self.take("<i")
            if kind == "v":
                return kind, self.take("<i")
            if kind == "n":
                return kind, self.take("<d")
            if kind == "s":
                return "n", float(self.take("<h"))
            if kind == "l":
                return "n", float(self.take("<i"))
            if kind == "h":
                length = self.take("<i")
                self.take(f"<{length}s")
                return kind, ""
            if kind == "f":
                return kind, self.take("<i")
            return kind, ""
        return _parse_prefix(token, self.fail, float, n_refs, counts=lambda: self.take("<i"))

    def pairs(self, count: int, what: str, value: type = float) -> list[tuple[int, float]]:
        return [(self.take("<i"), self.take("<i" if value is int else "<d")) for _ in range(count)]

    def bound(self, what: str) -> tuple[int, list[float]]:
        code = self.take("<B") - ord("0")
        need = {0: 2, 1: 1, 2: 1, 3: 0, 4: 1}.get(code)
        if code == 5:
            return code, [float(self.take("<i")), float(self.take("<i"))]
        if need is None:
            raise self.fail(f"{what}: unknown bound code {code}")
        return code, [self.take("<d") for _ in range(need)]


def _integer(value, fail, what: str) -> int:
    try:
        return int(value)
    except ValueError:
        raise fail(f"bad {what} {value!r}") from None


def _parse_prefix(token, fail, number, n_refs: int, counts=None) -> Node:
    """Parse one prefix expression iteratively (AMPL expressions can nest thousands deep).

    ``n_refs`` is the number of variables an expression may name (variables, then the defined
    variables read so far).
    """
    stack: list[list] = []
    while True:
        kind, value = token()
        if kind == "o":
            code = _integer(value, fail, "operator")
            op = BY_CODE.get(code)
            if op is None:
                raise fail(f"unsupported operator o{code} ({describe(code)})")
            if op.arity == -1:
                nargs = counts() if counts else int(_count_line(token, fail))
                if nargs < 1:
                    raise fail(f"sumlist with {nargs} operands")
            else:
                nargs = op.arity
            stack.append([code, nargs, []])
            continue
        if kind == "n":
            node: Node = ("n", float(number(value)) if isinstance(value, str) else float(value))
            if node[1] != node[1]:
                raise fail("NaN constant in an expression")
        elif kind == "v":
            node = ("v", _integer(value, fail, "variable"))
            if not 0 <= node[1] < n_refs:
                raise fail(f"variable index {node[1]} out of range 0..{n_refs - 1}")
        elif kind == "f":
            raise fail("imported functions are not supported")
        elif kind == "h":
            raise fail("string arguments are not supported in a smooth NLP")
        else:
            raise fail(f"unexpected token {kind!r} in an expression")
        while True:
            if not stack:
                return node
            frame = stack[-1]
            frame[2].append(node)
            if len(frame[2]) < frame[1]:
                break
            stack.pop()
            node = ("o", frame[0], tuple(frame[2]))


def _count_line(token, fail) -> int:
    kind, value = token()
    text = kind + str(value)
    try:
        return int(text)
    except ValueError:
        raise fail(f"expected the operand count of a sumlist, found {text!r}") from None


def _split_header(path: Path, data: bytes) -> tuple[list[str], int]:
    lines, pos = [], 0
    for number in range(10):
        end = data.find(b"\n", pos)
        if end < 0:
            raise NLFormatError(str(path), f"line {number + 1}", "the header has fewer than 10 lines")
        lines.append(data[pos:end].decode("ascii", errors="replace"))
        pos = end + 1
    return lines, pos


def _parse_header(path: Path, lines: list[str]) -> tuple[bool, list[int], dict[str, int], str]:
    first = lines[0]
    if not first or first[0] not in "gb":
        raise NLFormatError(str(path), "line 1", f"not an .nl file: the first line must start with 'g' or 'b', found {first[:20]!r}")
    name = first.split("# problem", 1)[1].strip() if "# problem" in first else ""
    try:
        options = [int(float(w)) for w in first[1:].split("#", 1)[0].split()]
    except ValueError:
        raise NLFormatError(str(path), "line 1", "option values must be numbers") from None
    header: dict[str, int] = {}
    for number, names in enumerate(HEADER_FIELDS, start=2):
        words = lines[number - 1].split("#", 1)[0].split()
        try:
            values = [int(w) for w in words]
        except ValueError:
            raise NLFormatError(str(path), f"line {number}", f"expected integers, found {lines[number - 1]!r}") from None
        minimum = {2: 5, 3: 2, 4: 2, 5: 3, 6: 4, 7: 5, 8: 2, 9: 2, 10: 5}[number]
        if len(values) < minimum:
            raise NLFormatError(str(path), f"line {number}", f"expected at least {minimum} values, found {len(values)}")
        header.update({k: v for k, v in zip(names, values)})
        header.update({k: 0 for k in names[len(values):]})
    negative = [k for k, v in header.items() if v < 0 and k != "nlvb"]  # AMPL before 1993 wrote nlvb = -1
    if negative:
        where = next(number for number, names in enumerate(HEADER_FIELDS, start=2) if negative[0] in names)
        raise NLFormatError(str(path), f"line {where}", f"negative counts ({', '.join(negative)})")
    header["n_defined"] = sum(header[k] for k in HEADER_FIELDS[-1])
    return first[0] == "b", options, header, name


def _check_header(path: Path, header: dict[str, int], body: int) -> None:
    """Counts the body cannot hold, or that contradict each other, are a corrupt header."""
    def fail(line: int, problem: str) -> NLFormatError:
        return NLFormatError(str(path), f"line {line}", f"header: {problem}")
    for key, what, size in MINIMUM_BYTES:
        if header[key] * size > body:
            raise fail(2 if key in ("n_vars", "n_cons", "n_objs") else 10 if key == "n_defined" else 8,
                       f"{header[key]} {what}, more than the {body}-byte body can hold")
    need = sum(header[key] * size for key, _, size in MINIMUM_BYTES)
    if need > body:
        raise fail(2, f"the counts need at least {need} body bytes, the body has {body}")
    h = header
    if h["n_ranges"] + h["n_eqns"] > h["n_cons"]:
        raise fail(2, f"{h['n_ranges']} ranges and {h['n_eqns']} equalities in {h['n_cons']} constraints")
    if h["nlc"] > h["n_cons"] or h["nlo"] > h["n_objs"]:
        raise fail(3, "more nonlinear constraints or objectives than constraints or objectives")
    nonlinear = max(h["nlvc"], h["nlvo"])
    if nonlinear > h["n_vars"] or h["nlvb"] > min(h["nlvc"], h["nlvo"]):
        raise fail(5, f"nonlinear variables {h['nlvc']} {h['nlvo']} {h['nlvb']} do not fit {h['n_vars']} variables")
    if (h["nlvbi"] > max(h["nlvb"], 0) or h["nlvci"] > h["nlvc"] - max(h["nlvb"], 0)
            or h["nlvoi"] > max(h["nlvo"] - h["nlvc"], 0)
            or h["nbv"] + h["niv"] + h["nwv"] > h["n_vars"] - nonlinear):
        raise fail(7, "the discrete variables do not fit their groups of variables")
    if h["nfunc"]:
        raise fail(6, "imported functions are not supported")
    if h["n_cc"] or h["n_nlcc"]:
        raise fail(3, "complementarity constraints are not supported")


def _integer_columns(header: dict[str, int]) -> np.ndarray:
    """Which .nl columns are integer: the last ``nlvbi``, ``nlvci``, ``nlvoi`` of the nonlinear groups
    (both, constraints only, objectives only) and the last ``nbv + niv`` columns."""
    h = header
    both, cons, objs = max(h["nlvb"], 0), h["nlvc"], max(h["nlvo"], h["nlvc"])
    integer = np.zeros(h["n_vars"], dtype=bool)
    for end, count in ((both, h["nlvbi"]), (cons, h["nlvci"]), (objs, h["nlvoi"]), (h["n_vars"], h["nbv"] + h["niv"])):
        integer[end - count:end] = True
    return integer


def read_nl(path: str | Path) -> NLProblem:
    """Read an .nl file; raises :class:`NLFormatError` with file, line/offset and problem."""
    path = Path(path)
    if not path.exists() and Path(f"{path}.nl").exists():
        path = Path(f"{path}.nl")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise NLFormatError(str(path), "open", e.strerror or str(e)) from None
    head, start = _split_header(path, data)
    binary, options, header, name = _parse_header(path, head)
    _check_header(path, header, len(data) - start)
    if binary:
        if header["arith"] not in (0, 1):
            raise NLFormatError(str(path), "line 6", f"binary arithmetic kind {header['arith']} (not little-endian IEEE) is not supported")
        cursor: _Text | _Binary = _Binary(path, data, start)
    else:
        text = data.decode("utf-8", errors="replace").split("\n")
        cursor = _Text(path, text, 10)
    return _parse_body(path, binary, options, header, name, cursor)


def _parse_body(path, binary, options, header, name, cur) -> NLProblem:
    n, m, no = header["n_vars"], header["n_cons"], header["n_objs"]
    con_exprs: list[Node | None] = [None] * m
    obj_exprs: list[Node | None] = [None] * no
    sense = np.zeros(no, dtype=np.int8)
    defined: list[DefinedVar] = []
    x0, given = np.zeros(n), np.zeros(n, dtype=bool)
    duals0: dict[int, float] = {}
    var_lb, var_ub = np.full(n, -np.inf), np.full(n, np.inf)
    con_lb, con_ub = np.full(m, -np.inf), np.full(m, np.inf)
    jac: dict[int, dict[int, float]] = {}  # rows with J entries; lists are built once the body checks out
    grad: dict[int, dict[int, float]] = {}
    kcounts = None
    suffixes: dict[tuple[str, str], Suffix] = {}
    logical: list[Node] = []
    seen: dict[str, int] = {}

    def index(value: int, limit: int, what: str) -> int:
        if not 0 <= value < limit:
            raise cur.fail_prev(f"{what} index {value} out of range 0..{limit - 1}")
        return value

    while not cur.at_end():
        key, args = cur.key()
        seen[key] = seen.get(key, 0) + 1
        if key in ("r", "b", "k") and seen[key] > 1:
            raise cur.fail_prev(f"a second {key} segment")
        if binary:
            ints = {"C": 1, "L": 1, "O": 2, "V": 3, "d": 1, "x": 1, "k": 1, "J": 2, "G": 2, "S": 2, "F": 3, "r": 0, "b": 0}
            if key not in ints:
                raise cur.fail(f"unknown segment key {key!r}")
            args = [str(cur.take("<i")) for _ in range(ints[key])]
        if key in ("C", "L", "O", "J", "G", "d", "x", "k", "V", "S", "F"):
            need = {"C": 1, "L": 1, "O": 2, "J": 2, "G": 2, "d": 1, "x": 1, "k": 1, "V": 3, "S": 2, "F": 3}[key]
            values = cur.ints(args, need, f"segment {key}") if not binary else [int(a) for a in args[:need]]
        if key == "C":
            i = index(values[0], m, "constraint")
            if con_exprs[i] is not None:
                raise cur.fail_prev(f"a second C segment for constraint {i}")
            con_exprs[i] = cur.expression(n + len(defined))
        elif key == "L":
            logical.append(cur.expression(n + len(defined)))
        elif key == "O":
            i = index(values[0], no, "objective")
            if obj_exprs[i] is not None:
                raise cur.fail_prev(f"a second O segment for objective {i}")
            if values[1] not in (0, 1):
                raise cur.fail_prev(f"objective sense {values[1]} (must be 0 minimise or 1 maximise)")
            sense[i] = values[1]
            obj_exprs[i] = cur.expression(n + len(defined))
        elif key == "V":
            i, j, usage = values
            if i != n + len(defined):
                raise cur.fail_prev(f"defined variable {i} out of order (expected {n + len(defined)})")
            linear = cur.pairs(j, "defined variable")
            defined.append(DefinedVar(i, linear, cur.expression(n + len(defined)), usage))
        elif key == "d":
            for i, v in cur.pairs(values[0], "initial dual"):
                duals0[index(i, m, "constraint")] = v
        elif key == "x":
            for i, v in cur.pairs(values[0], "initial primal"):
                x0[index(i, n, "variable")] = v
                given[i] = True
        elif key in ("r", "b"):
            count, lo, hi = (m, con_lb, con_ub) if key == "r" else (n, var_lb, var_ub)
            for i in range(count):
                code, vals = cur.bound("constraint bounds" if key == "r" else "variable bounds")
                if code == 5:
                    raise cur.fail_prev("complementarity constraints are not supported")
                if code == 0:
                    lo[i], hi[i] = vals
                elif code == 1:
                    hi[i] = vals[0]
                elif code == 2:
                    lo[i] = vals[0]
                elif code == 4:
                    lo[i] = hi[i] = vals[0]
        elif key == "k":
            if values[0] != max(n - 1, 0):
                raise cur.fail_prev(f"k segment has {values[0]} entries, expected {max(n - 1, 0)}")
            kcounts = np.array([(cur.take("<i") if binary else cur.ints(cur.line(), 1, "column count")[0]) for _ in range(values[0])], dtype=np.int64)
        elif key in ("J", "G"):
            rows, limit = (jac, m) if key == "J" else (grad, no)
            row = index(values[0], limit, "constraint" if key == "J" else "objective")
            if row in rows:
                raise cur.fail_prev(f"a second {key} segment for row {row}")
            target = rows[row] = {}
            for j, v in cur.pairs(values[1], f"segment {key}"):
                target[index(j, n, "variable")] = v
        elif key == "S":
            suffix = _suffix(cur, binary, values, args, {"var": n, "con": m, "obj": no, "problem": 1})
            suffixes[suffix.target, suffix.name] = suffix
        elif key == "F":
            raise cur.fail_prev("imported functions are not supported")
        else:
            raise cur.fail_prev(f"unknown segment key {key!r}")
    _check_counts(cur, header, con_exprs, obj_exprs, jac, grad, seen)
    if len(defined) != header["n_defined"] or len(logical) != header["n_lcons"]:
        raise cur.fail(f"the header announces {header['n_defined']} defined variables and {header['n_lcons']} logical "
                       f"constraints, the body holds {len(defined)} and {len(logical)}")
    _check_column_counts(cur, kcounts, jac, n)
    return NLProblem(
        path, binary, options, header, name,
        [e for e in con_exprs], [e for e in obj_exprs], sense, defined, x0, given, duals0,
        var_lb, var_ub, _integer_columns(header), con_lb, con_ub,
        [jac.get(i, {}) for i in range(m)], [grad.get(i, {}) for i in range(no)], kcounts, suffixes, logical, seen,
    )


def _suffix(cur, binary: bool, values: list[int], args: list[str], sizes: dict[str, int]) -> Suffix:
    """One ``S`` segment: ``S kind count name`` and ``count`` lines ``index value``."""
    kind, count = values
    if not 0 <= kind <= 7:
        raise cur.fail_prev(f"suffix kind {kind} (must be 0..7)")
    if binary:
        length = cur.take("<i")
        if not 0 < length <= 1000:
            raise cur.fail(f"suffix name length {length}")
        label = cur.take(f"<{length}s").decode("ascii", errors="replace")
    elif len(args) > 2:
        label = args[2]
    else:
        raise cur.fail_prev("suffix without a name")
    target = SUFFIX_TARGETS[kind & 3]
    items = cur.pairs(count, f"suffix {label}", float if kind & 4 else int)
    index = np.array([i for i, _ in items], dtype=np.int64)
    bad = index[(index < 0) | (index >= sizes[target])]
    if bad.size:
        raise cur.fail_prev(f"suffix {label}: {target} index {bad[0]} out of range 0..{sizes[target] - 1}")
    return Suffix(label, kind, index, np.array([v for _, v in items], dtype=np.float64 if kind & 4 else np.int64))


def _check_column_counts(cur, kcounts: np.ndarray | None, jac: dict[int, dict[int, float]], n: int) -> None:
    """The ``k`` segment must hold the cumulative Jacobian column counts of the first ``n - 1`` columns."""
    if kcounts is None or not n:
        return
    columns = np.fromiter((j for row in jac.values() for j in row), dtype=np.int64)
    expected = np.cumsum(np.bincount(columns, minlength=n))[:-1]
    wrong = np.flatnonzero(kcounts != expected)
    if wrong.size:
        raise cur.fail(f"k segment entry {wrong[0]} is {kcounts[wrong[0]]}, the J segments give {expected[wrong[0]]}")


def _check_counts(cur, header, con_exprs, obj_exprs, jac, grad, seen) -> None:
    missing_c = [i for i, e in enumerate(con_exprs) if e is None]
    if missing_c:
        raise cur.fail(f"the header announces {header['n_cons']} constraints but there is no C segment for constraint {missing_c[0]}")
    missing_o = [i for i, e in enumerate(obj_exprs) if e is None]
    if missing_o:
        raise cur.fail(f"the header announces {header['n_objs']} objectives but there is no O segment for objective {missing_o[0]}")
    if header["n_vars"] and "b" not in seen:
        raise cur.fail("no b (variable bounds) segment")
    if header["n_cons"] and "r" not in seen:
        raise cur.fail("no r (constraint bounds) segment")
    nzc = sum(len(r) for r in jac.values())
    if nzc != header["nzc"]:
        raise cur.fail(f"the header announces {header['nzc']} Jacobian nonzeros, the J segments hold {nzc}")
    nzo = sum(len(r) for r in grad.values())
    if nzo != header["nzo"]:
        raise cur.fail(f"the header announces {header['nzo']} gradient nonzeros, the G segments hold {nzo}")
