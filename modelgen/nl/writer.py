"""The .nl writer: a Model, laid out by :mod:`.layout`, into text (``g``) or binary (``b``) files.

Segments are written in the order C, O, d, x, r, b, k, J, G, S. Every segment is produced with
whole-array operations: a family's expression is planned once (:mod:`.tokens`) and all its
instances are formatted together, by token position where they all have the same tokens. Files are
written under temporary names, on a thread of their own (:mod:`.background`), and renamed only when
complete, so a failure never leaves a half-written ``.nl`` behind.
"""
from __future__ import annotations

import os
import re
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.model import Model
from .background import BackgroundWriter
from .interruption import InterruptGuard
from ..templating import render_template
from .layout import Entries, Layout, layout
from .names import column_names, row_names
from .nlmap import NLMap
from .opcodes import BY_CODE
from . import textblocks as tb
from .tokens import COUNT, NUMBER, OP, ROW, VAR, Column, Fixing, Plan, Stream, family_plan, stream

CHUNK = 1 << 16
UNIFORM_ROWS_MIN = 64
UNIFORM_WIDTH_MAX = 32


SUFFIX_TARGETS = {"var": 0, "con": 1, "obj": 2, "problem": 3}
TOKEN_BYTES = np.array([5, 5, 4, 5, 9], dtype=np.int64)  # by token kind: ROW, OP, COUNT, VAR, NUMBER
TOKEN_KEYS = np.frombuffer(b"Co\0vn", dtype=np.uint8)
OPERATOR_LABELS = np.array([BY_CODE[c].name.encode("ascii") if c in BY_CODE else b""
                            for c in range(max(BY_CODE) + 1)])


@dataclass(frozen=True)
class NLSuffix:
    """Suffix values sent to the solver: ``values`` in model order over the ``target``'s items.

    ``target`` is ``var``, ``con``, ``obj`` or ``problem``; a float dtype makes a real suffix,
    an integer dtype an integer one. Only nonzero values are written (an ``S`` segment).
    """

    name: str
    target: str
    values: np.ndarray

    @property
    def real(self) -> bool:
        return not np.issubdtype(np.asarray(self.values).dtype, np.integer)


def bound_codes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The .nl bound code of each row: 0 range, 1 upper, 2 lower, 3 free, 4 equal."""
    has_lo, has_hi = np.isfinite(lo), np.isfinite(hi)
    code = np.full(len(lo), 3, dtype=np.int8)
    code[has_lo & ~has_hi] = 2
    code[~has_lo & has_hi] = 1
    code[has_lo & has_hi] = 0
    code[has_lo & has_hi & (lo == hi)] = 4
    return code


def header_counts(lay: Layout, model: Model, binary: bool, rows: np.ndarray | None,
                  cols: np.ndarray | None) -> dict[str, object]:
    """The numbers of the ten header lines; name lengths only when names are written."""
    codes = bound_codes(lay.con_lo, lay.con_hi)
    return {
        "kind": "b" if binary else "g",
        "name": model.name,
        "n_vars": lay.n_vars,
        "n_cons": model.n_cons,
        "n_objs": len(model.objectives),
        "n_ranges": int((codes == 0).sum()),
        "n_eqns": int((codes == 4).sum()),
        "nlc": lay.nlc,
        "nlo": lay.nlo,
        "nlvc": lay.nlvc,
        "nlvo": lay.nlvo,
        "nlvb": lay.nlvb,
        "nbv": lay.nbv,
        "niv": lay.niv,
        "nlvbi": lay.nlvbi,
        "nlvci": lay.nlvci,
        "nlvoi": lay.nlvoi,
        "arith": 1 if binary else 0,
        "nnz_jac": int(len(lay.jacobian.cols)),
        "nnz_grad": int(len(lay.gradients.cols)),
        "max_row": int(np.strings.str_len(rows).max(initial=0)) if rows is not None else 0,
        "max_col": int(np.strings.str_len(cols).max(initial=0)) if cols is not None else 0,
    }


class _Entries(ABC):
    """``J``/``G`` segments, shared by both back ends: long runs of rows with the same entry count
    (a family's rows usually are) go to ``_uniform_entries`` as one record per row, the other rows
    to ``_general_entries``."""

    def entries(self, key: str, entries: Entries, first: int = 0) -> None:
        for rows, width in _row_runs(entries):
            if width:
                self._uniform_entries(key, entries, rows, width, first)
            else:
                self._general_entries(key, entries, rows, first)

    @abstractmethod
    def _uniform_entries(self, key: str, entries: Entries, rows: np.ndarray, width: int, first: int) -> None:
        """Rows ``rows``, each with ``width`` entries."""

    @abstractmethod
    def _general_entries(self, key: str, entries: Entries, rows: np.ndarray, first: int) -> None:
        """Rows ``rows``, of any lengths."""


class _Text(_Entries):
    """Text back end: one token a line, optional ``#`` comments, formatted as byte blocks."""

    def __init__(self, out: BackgroundWriter, var_rank: np.ndarray, var_labels: np.ndarray | None,
                 row_labels: np.ndarray | None):
        self.out, self.var_rank = out, var_rank
        self.comments = var_labels is not None
        self.var_labels = tb.fixed_width(var_labels) if var_labels is not None else None
        self.row_labels = tb.fixed_width(row_labels) if row_labels is not None else None

    def write_lines(self, lines: list[str]) -> None:
        self.out.write(("\n".join(lines) + "\n").encode("ascii"))

    def _tokens(self, tokens: Stream) -> bytes:
        """One line per token: ``C<row>``, ``o<code>``, ``<count>``, ``v<column>``, ``n<number>``,
        formatted for the whole stream at once (each kind's fields masked to its tokens)."""
        kind, n = tokens.kind, len(tokens.kind)
        is_var, is_number = kind == VAR, kind == NUMBER
        integers = tokens.integer.copy()
        integers[is_var] = self.var_rank[integers[is_var]]
        blocks = [tb.masked(tb.const_block(text, n), kind == k) for k, text in ((ROW, "C"), (OP, "o"), (VAR, "v"), (NUMBER, "n"))]
        blocks += [tb.masked(tb.int_block(integers), ~is_number), tb.masked(tb.number_block(tokens.number), is_number)]
        if self.comments:
            labels = np.zeros(n, dtype=self.label_dtype(tokens))
            is_op, is_row = kind == OP, kind == ROW
            labels[is_op] = OPERATOR_LABELS[tokens.integer[is_op]]
            labels[is_var] = self.var_labels[tokens.integer[is_var]]
            if self.row_labels is not None:
                labels[is_row] = self.row_labels[tokens.integer[is_row]]
            blocks += [tb.masked(tb.const_block("\t#", n), labels != b""), (tb.Field("s", labels),)]
        return tb.join(blocks + [tb.const_block("\n", n)], n)

    def _columns(self, columns: list[Column], rows: np.ndarray) -> bytes:
        """Instances that have the same tokens, one field per token position: text where the
        position's line is the same in every instance, numbers and columns where it varies."""
        n = len(rows)
        blocks: list[tb.Block] = [tb.const_block("C", n), tb.int_block(rows)]
        text = "\n"
        for column in columns:
            if column.kind == VAR:
                blocks += [tb.const_block(text + "v", n), tb.int_block(self.var_rank[column.integer])]
                text = "\n"
            elif column.kind == NUMBER and not _same_number(column.number):
                blocks += [tb.const_block(text + "n", n), tb.number_block(column.number)]
                text = "\n"
            elif column.kind == NUMBER:
                text += f"n{tb.number_strings(np.ravel(column.number)[:1])[0]}\n"
            else:
                text += f"{'o' if column.kind == OP else ''}{column.integer}\n"
        return tb.join(blocks + [tb.const_block(text, n)], n)

    def label_dtype(self, tokens: Stream) -> np.dtype:
        widths = [OPERATOR_LABELS.dtype.itemsize, self.var_labels.dtype.itemsize]
        if self.row_labels is not None:
            widths.append(self.row_labels.dtype.itemsize)
        return np.dtype(f"S{max(widths)}")

    def constraints(self, first: int, n: int, family: Plan) -> None:
        """``C`` segments of rows ``first .. first+n-1``, one planned family."""
        for start in range(0, n, CHUNK):
            elements = np.arange(start, min(n, start + CHUNK))
            columns = None if self.comments else _uniform_columns(family, elements)
            self.out.write(self._tokens(stream(family, elements, first + elements)) if columns is None
                           else self._columns(columns, first + elements))

    def objective(self, index: int, sense: int, name: str, family: Plan) -> None:
        label = f"\t#{name}" if self.comments else ""
        self.out.write(f"O{index} {sense}{label}\n".encode("ascii"))
        self.out.write(self._tokens(stream(family, np.zeros(1, dtype=np.int64))))

    def pairs(self, key: str, index: np.ndarray, values: np.ndarray) -> None:
        self.write_lines([f"{key}{len(index)}"])
        n = len(index)
        if n:
            self.out.write(tb.join([tb.int_block(index), tb.const_block(" ", n), tb.number_block(values),
                                    tb.const_block("\n", n)], n))

    def suffix(self, kind: int, name: str, index: np.ndarray, values: np.ndarray) -> None:
        self.write_lines([f"S{kind} {len(index)} {name}"])
        n = len(index)
        if n:
            self.out.write(tb.join([tb.int_block(index), tb.const_block(" ", n), tb.number_block(values.astype(float)),
                                    tb.const_block("\n", n)], n))

    def bounds(self, key: str, lo: np.ndarray, hi: np.ndarray, names: np.ndarray | None) -> None:
        code = bound_codes(lo, hi)
        n = len(code)
        lo_block = tb.number_block(np.where(np.isfinite(lo), lo, 0))
        hi_block = tb.number_block(np.where(np.isfinite(hi), hi, 0))
        blocks = [tb.int_block(code),
                  tb.masked(tb.const_block(" ", n), np.isin(code, (0, 2, 4))), tb.masked(lo_block, np.isin(code, (0, 2, 4))),
                  tb.masked(tb.const_block(" ", n), np.isin(code, (0, 1))), tb.masked(hi_block, np.isin(code, (0, 1)))]
        if self.comments and names is not None:
            blocks += [tb.const_block("\t#", n), tb.text_block(names)]
        self.write_lines([key])
        self.out.write(tb.join(blocks + [tb.const_block("\n", n)], n))

    def column_counts(self, counts: np.ndarray) -> None:
        self.write_lines([f"k{len(counts)}"])
        self.out.write(tb.join([tb.int_block(counts), tb.const_block("\n", len(counts))], len(counts)))

    def _uniform_entries(self, key: str, entries: Entries, rows: np.ndarray, width: int, first: int) -> None:
        for at in range(0, len(rows), CHUNK):
            part = rows[at:at + CHUNK]
            n = len(part)
            span = slice(int(entries.indptr[part[0]]), int(entries.indptr[part[-1] + 1]))
            cols = tb.split(tb.int_block(entries.cols[span].reshape(n, width).T.reshape(-1)), n)
            vals = tb.split(tb.number_block(entries.vals[span].reshape(n, width).T.reshape(-1)), n)
            blocks = [tb.const_block(key, n), tb.int_block(part + first), tb.const_block(f" {width}\n", n)]
            for c, v in zip(cols, vals):
                blocks += [c, tb.const_block(" ", n), v, tb.const_block("\n", n)]
            self.out.write(tb.join(blocks, n))

    def _general_entries(self, key: str, entries: Entries, rows: np.ndarray, first: int) -> None:
        """Rows of any lengths: each entry line carries its row's header, shown on the first entry."""
        for at in range(0, len(rows), CHUNK):
            part = rows[at:at + CHUNK]
            lengths = entries.indptr[part + 1] - entries.indptr[part]
            offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
            nnz = int(lengths.sum())
            owner = np.repeat(np.arange(len(part)), lengths)
            index = _entry_index(entries.indptr, part, lengths)
            headers = tb.stack([tb.const_block(key, len(part)), tb.int_block(part + first), tb.const_block(" ", len(part)),
                                tb.int_block(lengths), tb.const_block("\n", len(part))], len(part))
            opens_row = np.zeros(nnz, dtype=bool)
            opens_row[offsets] = True
            self.out.write(tb.join([tb.masked(tb.take(headers, owner), opens_row), tb.int_block(entries.cols[index]),
                                    tb.const_block(" ", nnz), tb.number_block(entries.vals[index]),
                                    tb.const_block("\n", nnz)], nnz))


class _Binary(_Entries):
    """Binary back end: one-character keys, 32-bit little-endian ints, 64-bit doubles."""

    def __init__(self, out: BackgroundWriter, var_rank: np.ndarray):
        self.out, self.var_rank = out, var_rank

    def write_lines(self, lines: list[str]) -> None:
        self.out.write(("\n".join(lines) + "\n").encode("ascii"))

    def _tokens(self, tokens: Stream) -> bytes:
        """Each token as its key byte (none for a count) and a 32-bit int or a 64-bit double."""
        kind = tokens.kind
        width = TOKEN_BYTES[kind]
        offset = np.cumsum(width) - width
        buf = np.zeros(int(width.sum()), dtype=np.uint8)
        keyed = kind != COUNT
        buf[offset[keyed]] = TOKEN_KEYS[kind[keyed]]
        integers = tokens.integer.copy()
        is_var, is_number = kind == VAR, kind == NUMBER
        integers[is_var] = self.var_rank[integers[is_var]]
        ints = ~is_number
        at = offset[ints] + keyed[ints]
        buf[at[:, None] + np.arange(4)] = integers[ints].astype("<i4").view(np.uint8).reshape(-1, 4)
        _put_doubles(buf, offset[is_number] + 1, tokens.number[is_number])
        return buf.tobytes()

    def _columns(self, columns: list[Column], rows: np.ndarray) -> bytes:
        """Instances that have the same tokens as fixed-size records, one pair of fields (key,
        value) per token position."""
        fields: list[tuple[str, str]] = [("C", "S1"), ("row", "<i4")]
        for at, column in enumerate(columns):
            if column.kind != COUNT:
                fields.append((f"key{at}", "S1"))
            fields.append((f"value{at}", "<f8" if column.kind == NUMBER else "<i4"))
        records = np.empty(len(rows), dtype=fields)
        records["C"], records["row"] = b"C", rows
        for at, column in enumerate(columns):
            if column.kind != COUNT:
                records[f"key{at}"] = TOKEN_KEYS[column.kind:column.kind + 1].tobytes()
            records[f"value{at}"] = (column.number if column.kind == NUMBER else
                                     self.var_rank[column.integer] if column.kind == VAR else column.integer)
        return records.tobytes()

    def constraints(self, first: int, n: int, family: Plan) -> None:
        for start in range(0, n, CHUNK):
            elements = np.arange(start, min(n, start + CHUNK))
            columns = _uniform_columns(family, elements)
            self.out.write(self._tokens(stream(family, elements, first + elements)) if columns is None
                           else self._columns(columns, first + elements))

    def objective(self, index: int, sense: int, name: str, family: Plan) -> None:
        self.out.write(b"O" + np.array([index, sense], dtype="<i4").tobytes())
        self.out.write(self._tokens(stream(family, np.zeros(1, dtype=np.int64))))

    def pairs(self, key: str, index: np.ndarray, values: np.ndarray) -> None:
        self.out.write(key.encode() + np.int32(len(index)).tobytes())
        rec = np.zeros(len(index), dtype=[("i", "<i4"), ("v", "<f8")])
        rec["i"], rec["v"] = index, values
        self.out.write(rec.tobytes())

    def suffix(self, kind: int, name: str, index: np.ndarray, values: np.ndarray) -> None:
        label = name.encode("ascii")
        self.out.write(b"S" + np.array([kind, len(index), len(label)], dtype="<i4").tobytes() + label)
        rec = np.zeros(len(index), dtype=[("i", "<i4"), ("v", "<f8" if kind & 4 else "<i4")])
        rec["i"], rec["v"] = index, values
        self.out.write(rec.tobytes())

    def bounds(self, key: str, lo: np.ndarray, hi: np.ndarray, names: np.ndarray | None) -> None:
        code = bound_codes(lo, hi)
        count = np.select([code == 0, code == 3], [2, 0], 1)
        length = 1 + 8 * count
        offset = np.concatenate([[0], np.cumsum(length)[:-1]])
        buf = np.zeros(int(length.sum()), dtype=np.uint8)
        buf[offset] = code.astype(np.uint8) + ord("0")
        first = np.where(code == 1, hi, lo)
        _put_doubles(buf, offset[count >= 1] + 1, first[count >= 1])
        _put_doubles(buf, offset[count == 2] + 9, hi[count == 2])
        self.out.write(key.encode() + buf.tobytes())

    def column_counts(self, counts: np.ndarray) -> None:
        self.out.write(b"k" + np.int32(len(counts)).tobytes() + counts.astype("<i4").tobytes())

    def _uniform_entries(self, key: str, entries: Entries, rows: np.ndarray, width: int, first: int) -> None:
        span = slice(int(entries.indptr[rows[0]]), int(entries.indptr[rows[-1] + 1]))
        rec = np.empty(len(rows), dtype=[("k", "S1"), ("i", "<i4"), ("m", "<i4"),
                                         ("j", [("c", "<i4"), ("v", "<f8")], (width,))])
        rec["k"], rec["i"], rec["m"] = key, rows + first, width
        rec["j"]["c"] = entries.cols[span].reshape(-1, width)
        rec["j"]["v"] = entries.vals[span].reshape(-1, width)
        self.out.write(rec.tobytes())

    def _general_entries(self, key: str, entries: Entries, rows: np.ndarray, first: int) -> None:
        if not len(rows):
            return
        lengths = entries.indptr[rows + 1] - entries.indptr[rows]
        index = _entry_index(entries.indptr, rows, lengths)
        head = np.zeros(len(rows), dtype=[("k", "S1"), ("i", "<i4"), ("m", "<i4")])
        head["k"], head["i"], head["m"] = key, rows + first, lengths
        body = np.zeros(len(index), dtype=[("j", "<i4"), ("v", "<f8")])
        body["j"], body["v"] = entries.cols[index], entries.vals[index]
        head_bytes = head.view(np.uint8).reshape(-1, 9)
        body_bytes = body.view(np.uint8).reshape(-1, 12)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        buf = np.zeros(len(rows) * 9 + len(body) * 12, dtype=np.uint8)
        buf[(np.arange(len(rows)) * 9 + starts * 12)[:, None] + np.arange(9)] = head_bytes
        entry_row = np.repeat(np.arange(len(rows)), lengths)
        buf[((entry_row + 1) * 9 + np.arange(len(body)) * 12)[:, None] + np.arange(12)] = body_bytes
        self.out.write(buf.tobytes())


def _entry_index(indptr: np.ndarray, rows: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Positions in ``cols``/``vals`` of the entries of ``rows``, row after row."""
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    owner = np.repeat(np.arange(len(rows)), lengths)
    return indptr[rows][owner] + np.arange(int(lengths.sum())) - offsets[owner]


def _row_runs(entries: Entries) -> list[tuple[np.ndarray, int]]:
    """The non-empty rows in order, as ``(rows, width)`` pieces: ``width`` > 0 for a long run of rows
    with ``width`` entries each (written as uniform records), 0 for rows of mixed lengths."""
    lengths = np.diff(entries.indptr)
    present = np.flatnonzero(lengths)
    change = np.flatnonzero(np.diff(lengths[present])) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [len(present)]])
    width = lengths[present[starts]] if len(present) else np.zeros(0, np.int64)
    uniform = (stops - starts >= UNIFORM_ROWS_MIN) & (width <= UNIFORM_WIDTH_MAX)
    pieces: list[tuple[np.ndarray, int]] = []
    pending = 0
    for i in np.flatnonzero(uniform):
        if pending < starts[i]:
            pieces.append((present[pending:starts[i]], 0))
        pieces.append((present[starts[i]:stops[i]], int(width[i])))
        pending = stops[i]
    if pending < len(present):
        pieces.append((present[pending:], 0))
    return pieces


def _uniform_columns(family: Plan, elements: np.ndarray) -> list[Column] | None:
    """The instances' tokens by position, when they all have the same tokens and there are at
    least as many instances as positions (so that each position's array operations pay)."""
    if len(elements) < UNIFORM_ROWS_MIN or family.counts[elements[0]] > len(elements):
        return None
    return family.columns(elements)


def _same_number(values: np.ndarray | float) -> bool:
    """Whether a position's numbers are one value (bit for bit) in every instance."""
    if np.ndim(values) == 0:
        return True
    bits = np.asarray(values, dtype=np.float64).view(np.int64)
    return bool((bits == bits[0]).all())


def _put_doubles(buf: np.ndarray, offsets: np.ndarray, values: np.ndarray) -> None:
    buf[offsets[:, None] + np.arange(8)] = np.asarray(values, dtype="<f8").view(np.uint8).reshape(-1, 8)


def _write_body(back: _Text | _Binary, model: Model, lay: Layout, row_labels: np.ndarray | None,
                col_labels: np.ndarray | None, dual_init: np.ndarray | None, suffixes: Sequence[NLSuffix]) -> None:
    for _, body, first in lay.families:
        if body.is_nonlinear:
            back.constraints(first, body.size, family_plan(body.nonlinear, body.shape, lay.fixing))
    if model.n_cons > lay.nlc:
        back.constraints(lay.nlc, model.n_cons - lay.nlc, family_plan([], (model.n_cons - lay.nlc,)))
    for i, obj in enumerate(model.objectives):
        back.objective(i, obj.sense, obj.name, family_plan(obj.body.nonlinear, (), lay.fixing,
                                                           float(lay.objective_constants[i])))
    if dual_init is not None:
        duals = np.asarray(dual_init, dtype=float)[lay.con_perm]
        rows = np.flatnonzero(duals)
        back.pairs("d", rows, duals[rows])
    rows = np.flatnonzero(lay.var_init)
    back.pairs("x", rows, lay.var_init[rows])
    if model.n_cons:
        back.bounds("r", lay.con_lo, lay.con_hi, row_labels[: model.n_cons] if row_labels is not None else None)
    if lay.n_vars:
        back.bounds("b", lay.var_lo, lay.var_hi, col_labels)
        counts = np.bincount(lay.jacobian.cols, minlength=lay.n_vars)
        back.column_counts(np.cumsum(counts)[:-1])
    back.entries("J", lay.jacobian)
    back.entries("G", lay.gradients)
    for suffix in suffixes:
        _write_suffix(back, suffix, lay)


def _write_suffix(back: _Text | _Binary, suffix: NLSuffix, lay: Layout) -> None:
    """One ``S`` segment: the suffix's nonzero values, in ``.nl`` order."""
    values = np.asarray(suffix.values).reshape(-1)
    perm = {"var": lay.var_perm, "con": lay.con_perm}.get(suffix.target)
    ordered = values[perm] if perm is not None else values
    index = np.flatnonzero(ordered)
    kind = SUFFIX_TARGETS[suffix.target] | (4 if suffix.real else 0)
    back.suffix(kind, suffix.name, index, ordered[index])


def model_suffixes(model: Model) -> list[NLSuffix]:
    """The model's suffix declarations, one :class:`NLSuffix` per name and target kind: values over all
    the kind's items (zero where none was declared), real when any declaration is real."""
    sizes = {"var": model.n_vars, "con": model.n_cons, "obj": len(model.objectives)}
    grouped: dict[tuple[str, str], list] = {}
    for declaration in model.suffixes:
        grouped.setdefault((declaration.name, declaration.target), []).append(declaration)
    out = []
    for (name, target), declarations in grouped.items():
        real = any(not np.issubdtype(d.values.dtype, np.integer) for d in declarations)
        values = np.zeros(sizes[target], dtype=np.float64 if real else np.int64)
        for d in declarations:
            values[d.start:d.start + d.values.size] = d.values
        out.append(NLSuffix(name, target, values))
    return out


def _check_suffixes(suffixes: Sequence[NLSuffix], model: Model) -> None:
    """Each suffix must name a known target, carry one finite value per item (integers within 32 bits),
    have a name the format can hold, and appear once per target."""
    sizes = {"var": model.n_vars, "con": model.n_cons, "obj": len(model.objectives), "problem": 1}
    seen = set()
    for suffix in suffixes:
        if suffix.target not in sizes:
            raise ValueError(f"suffix {suffix.name!r}: target must be one of {', '.join(sizes)}, got {suffix.target!r}")
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", suffix.name):
            raise ValueError(f"suffix name must be letters, digits and '_', got {suffix.name!r}")
        values = np.asarray(suffix.values)
        if values.size != sizes[suffix.target] or not np.isfinite(values.astype(float)).all():
            raise ValueError(f"suffix {suffix.name!r} needs {sizes[suffix.target]} finite values for its "
                             f"{suffix.target} target, got {values.size}")
        if not suffix.real and values.size and np.abs(values).max() > np.iinfo(np.int32).max:
            raise ValueError(f"suffix {suffix.name!r}: integer values must fit in 32 bits")
        if (suffix.name, suffix.target) in seen:
            raise ValueError(f"suffix {suffix.name!r} on {suffix.target} is given twice")
        seen.add((suffix.name, suffix.target))


def write_nl(model: Model, stub: str | os.PathLike[str], binary: bool = False, comments: bool = False,
             names: bool = True, dual_init: np.ndarray | None = None, suffixes: Sequence[NLSuffix] = ()) -> NLMap:
    """Write ``stub.nl`` (and ``stub.row``/``stub.col`` when ``names``) and return the position map.

    ``dual_init`` (model order) becomes the ``d`` segment; the model's suffixes (``Model.suffix``)
    and ``suffixes`` become ``S`` segments.
    """
    stub_path = Path(stub)
    if stub_path.suffix == ".nl":
        stub_path = stub_path.parent / stub_path.stem
    lay = layout(model)
    if dual_init is not None and np.shape(dual_init) != (model.n_cons,):
        raise ValueError(f"dual_init must have one value per constraint ({model.n_cons}), got shape {np.shape(dual_init)}")
    suffixes = model_suffixes(model) + list(suffixes)
    _check_suffixes(suffixes, model)
    labelled = names or (comments and not binary)
    rows = row_names(model, lay) if labelled else None
    model_cols = column_names(model) if labelled else None   # in model order; cols in .nl order
    cols = model_cols[lay.var_perm] if labelled else None
    header = render_template("nl_header.j2", **header_counts(lay, model, binary, rows if names else None,
                                                            cols if names else None))
    targets = {".nl": Path(f"{stub_path}.nl")}
    if names:
        targets[".row"] = Path(f"{stub_path}.row")
        targets[".col"] = Path(f"{stub_path}.col")
    stub_path.parent.mkdir(parents=True, exist_ok=True)
    temps = {k: p.with_name(f".{p.name}.{os.getpid()}.tmp") for k, p in targets.items()}
    guard = InterruptGuard()  # SIGTERM and Ctrl-C raise, so that `finally` removes the temporary files
    try:
        guard.start()
        with open(temps[".nl"], "wb") as file, BackgroundWriter(file) as out:
            out.write(header.encode("ascii"))
            text_comments = comments and not binary
            back = (_Binary(out, lay.var_rank) if binary else
                    _Text(out, lay.var_rank, model_cols if comments else None, rows if comments else None))
            _write_body(back, model, lay, rows if text_comments else None, cols if text_comments else None, dual_init,
                        suffixes)
        if names:
            for key, labels in ((".row", rows), (".col", cols)):
                with open(temps[key], "w", encoding="ascii") as out:
                    if len(labels):
                        out.write("\n".join(labels.tolist()) + "\n")
        with guard.deferred():
            for key, path in targets.items():
                os.replace(temps[key], path)
    finally:
        for tmp in temps.values():
            if tmp.exists():
                tmp.unlink()
        guard.stop()
    return NLMap.from_layout(model, lay, targets[".nl"], targets.get(".row"), targets.get(".col"), binary)
