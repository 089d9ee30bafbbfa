"""The .nl writer: a Model, laid out by :mod:`.layout`, into text (``g``) or binary (``b``) files.

Segments are written in the order C, O, d, x, r, b, k, J, G. Every segment is produced with
whole-array operations: a family's expression is rendered once into token columns and all its
instances are formatted together. Files are written under temporary names and renamed only when
complete, so a failure never leaves a half-written ``.nl`` behind.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO, Callable

import numpy as np

from ..model.model import Model
from ..templating import render_template
from .layout import Entries, Layout, layout
from .names import column_names, row_names
from .nlmap import NLMap
from .opcodes import BY_CODE
from .tokens import Column, render_terms

STR = np.dtypes.StringDType()
CHUNK = 1 << 16


def format_numbers(values: np.ndarray) -> np.ndarray:
    """Shortest round-trip decimal text of each value; integral values without a trailing '.0'."""
    values = np.asarray(values, dtype=float)
    text = values.astype(STR)
    integral = (values == np.round(values)) & (np.abs(values) < 2.0**53)
    if integral.any():
        text[integral] = values[integral].astype(np.int64).astype(STR)
    return text


def _format_number(value: float) -> str:
    return str(format_numbers(np.asarray([value]))[0])


def bound_codes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The .nl bound code of each row: 0 range, 1 upper, 2 lower, 3 free, 4 equal."""
    has_lo, has_hi = np.isfinite(lo), np.isfinite(hi)
    code = np.full(len(lo), 3, dtype=np.int8)
    code[has_lo & ~has_hi] = 2
    code[~has_lo & has_hi] = 1
    code[has_lo & has_hi] = 0
    code[has_lo & has_hi & (lo == hi)] = 4
    return code


def header_counts(lay: Layout, model: Model, binary: bool, names: bool) -> dict[str, object]:
    """The numbers of the ten header lines."""
    codes = bound_codes(lay.con_lo, lay.con_hi)
    rows, cols = row_names(model, lay), column_names(model)
    return {
        "kind": "b" if binary else "g",
        "name": model.name,
        "n_vars": model.n_vars,
        "n_cons": model.n_cons,
        "n_objs": len(model.objectives),
        "n_ranges": int((codes == 0).sum()),
        "n_eqns": int((codes == 4).sum()),
        "nlc": lay.nlc,
        "nlo": lay.nlo,
        "nlvc": lay.nlvc,
        "nlvo": lay.nlvo,
        "nlvb": lay.nlvb,
        "arith": 1 if binary else 0,
        "nnz_jac": int(len(lay.jacobian.cols)),
        "nnz_grad": int(len(lay.gradients.cols)),
        "max_row": max((len(r) for r in rows), default=0) if names else 0,
        "max_col": max((len(c) for c in cols), default=0) if names else 0,
    }


class _Text:
    """Text back end: one token a line, optional ``#`` comments."""

    def __init__(self, out: BinaryIO, var_tokens: np.ndarray, comments: bool):
        self.out, self.var_tokens, self.comments = out, var_tokens, comments

    def write_lines(self, lines: np.ndarray | list[str]) -> None:
        if len(lines):
            self.out.write(("\n".join(lines.tolist() if isinstance(lines, np.ndarray) else lines) + "\n").encode("ascii"))

    def _column(self, c: Column, rows: slice) -> str | np.ndarray:
        if c.kind == "o":
            return f"o{c.value}\t#{BY_CODE[int(c.value)].name}" if self.comments else f"o{c.value}"
        if c.kind == "c":
            return str(c.value)
        if c.kind == "v":
            return self.var_tokens[c.value[rows]]
        return np.strings.add("n", format_numbers(c.value[rows])) if c.varies else "n" + _format_number(c.value)

    def expressions(self, headers: Callable[[slice], np.ndarray], columns: list[Column], n: int) -> None:
        for start in range(0, n, CHUNK):
            rows = slice(start, min(n, start + CHUNK))
            acc = headers(rows)
            for c in columns:
                acc = np.strings.add(np.strings.add(acc, "\n"), self._column(c, rows))
            self.write_lines(acc)

    def pairs(self, key: str, index: np.ndarray, values: np.ndarray) -> None:
        self.write_lines([f"{key}{len(index)}"])
        self.write_lines(np.strings.add(np.strings.add(index.astype(STR), " "), format_numbers(values)))

    def bounds(self, key: str, lo: np.ndarray, hi: np.ndarray, names: np.ndarray | None) -> None:
        code = bound_codes(lo, hi)
        lo_t, hi_t = format_numbers(np.where(np.isfinite(lo), lo, 0)), format_numbers(np.where(np.isfinite(hi), hi, 0))
        line = np.full(len(lo), "3", dtype=STR)
        line[code == 0] = np.strings.add(np.strings.add("0 ", lo_t[code == 0]), np.strings.add(" ", hi_t[code == 0]))
        line[code == 1] = np.strings.add("1 ", hi_t[code == 1])
        line[code == 2] = np.strings.add("2 ", lo_t[code == 2])
        line[code == 4] = np.strings.add("4 ", lo_t[code == 4])
        if self.comments and names is not None:
            line = np.strings.add(np.strings.add(line, "\t#"), names)
        self.write_lines([key])
        self.write_lines(line)

    def column_counts(self, counts: np.ndarray) -> None:
        self.write_lines([f"k{len(counts)}"])
        self.write_lines(counts.astype(STR))

    def entries(self, key: str, entries: Entries, first: int = 0) -> None:
        lengths = np.diff(entries.indptr)
        present = np.flatnonzero(lengths)
        if not len(present):
            return
        headers = np.strings.add(np.strings.add(f"{key}", (present + first).astype(STR)),
                                 np.strings.add(" ", lengths[present].astype(STR)))
        body = np.strings.add(np.strings.add(entries.cols.astype(STR), " "), format_numbers(entries.vals))
        out = np.empty(len(present) + len(body), dtype=STR)
        head_pos = entries.indptr[present] + np.arange(len(present))
        out[head_pos] = headers
        mask = np.ones(len(out), dtype=bool)
        mask[head_pos] = False
        out[mask] = body
        self.write_lines(out)


class _Binary:
    """Binary back end: one-character keys, 32-bit little-endian ints, 64-bit doubles."""

    def __init__(self, out: BinaryIO, var_rank: np.ndarray):
        self.out, self.var_rank = out, var_rank

    def write_lines(self, lines: list[str]) -> None:
        self.out.write(("\n".join(lines) + "\n").encode("ascii"))

    def expressions(self, headers: Callable[[slice], np.ndarray], columns: list[Column], n: int,
                    header_ints: int = 1) -> None:
        fields: list[tuple[str, str]] = [("h", "S1")] + [(f"h{i}", "<i4") for i in range(header_ints)]
        for i, c in enumerate(columns):
            if c.kind == "c":
                fields.append((f"c{i}", "<i4"))
            else:
                fields += [(f"k{i}", "S1"), (f"c{i}", "<f8" if c.kind == "n" else "<i4")]
        dtype = np.dtype(fields)
        for start in range(0, n, CHUNK):
            rows = slice(start, min(n, start + CHUNK))
            rec = np.zeros(rows.stop - rows.start, dtype=dtype)
            key, ints = headers(rows)
            rec["h"] = key
            for i in range(header_ints):
                rec[f"h{i}"] = ints[i]
            for i, c in enumerate(columns):
                if c.kind != "c":
                    rec[f"k{i}"] = c.kind
                value = c.value[rows] if c.varies else c.value
                rec[f"c{i}"] = self.var_rank[value] if c.kind == "v" else value
            self.out.write(rec.tobytes())

    def pairs(self, key: str, index: np.ndarray, values: np.ndarray) -> None:
        self.out.write(key.encode() + np.int32(len(index)).tobytes())
        rec = np.zeros(len(index), dtype=[("i", "<i4"), ("v", "<f8")])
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

    def entries(self, key: str, entries: Entries, first: int = 0) -> None:
        lengths = np.diff(entries.indptr)
        present = np.flatnonzero(lengths)
        if not len(present):
            return
        head = np.zeros(len(present), dtype=[("k", "S1"), ("i", "<i4"), ("m", "<i4")])
        head["k"], head["i"], head["m"] = key, present + first, lengths[present]
        body = np.zeros(len(entries.cols), dtype=[("j", "<i4"), ("v", "<f8")])
        body["j"], body["v"] = entries.cols, entries.vals
        head_bytes = head.view(np.uint8).reshape(-1, 9)
        body_bytes = body.view(np.uint8).reshape(-1, 12)
        head_off = np.arange(len(present)) * 9 + entries.indptr[present] * 12
        buf = np.zeros(len(present) * 9 + len(body) * 12, dtype=np.uint8)
        buf[head_off[:, None] + np.arange(9)] = head_bytes
        entry_row = np.repeat(np.arange(len(present)), lengths[present])
        body_off = (entry_row + 1) * 9 + np.arange(len(body)) * 12
        buf[body_off[:, None] + np.arange(12)] = body_bytes
        self.out.write(buf.tobytes())


def _put_doubles(buf: np.ndarray, offsets: np.ndarray, values: np.ndarray) -> None:
    buf[offsets[:, None] + np.arange(8)] = np.asarray(values, dtype="<f8").view(np.uint8).reshape(-1, 8)


def _write_body(back: _Text | _Binary, model: Model, lay: Layout, binary: bool, comments: bool,
                row_labels: np.ndarray | None, col_labels: np.ndarray | None,
                dual_init: np.ndarray | None) -> None:
    for name, body, first in lay.families:
        if not body.is_nonlinear:
            continue
        columns = render_terms(body.nonlinear, body.shape)
        if binary:
            back.expressions(lambda rows, f=first: ("C", [np.arange(rows.start, rows.stop) + f]), columns, body.size)
        else:
            back.expressions(_text_headers("C", first, row_labels, comments), columns, body.size)
    linear_start = lay.nlc
    n_linear = model.n_cons - linear_start
    if n_linear:
        zero = [Column("n", 0.0)]
        if binary:
            back.expressions(lambda rows: ("C", [np.arange(rows.start, rows.stop) + linear_start]), zero, n_linear)
        else:
            back.expressions(_text_headers("C", linear_start, row_labels, comments), zero, n_linear)
    for i, obj in enumerate(model.objectives):
        columns = render_terms(obj.body.nonlinear, (), float(obj.body.const[0]))
        if binary:
            back.expressions(lambda rows, i=i, s=obj.sense: ("O", [np.full(1, i), np.full(1, s)]), columns, 1, header_ints=2)
        else:
            label = f"\t#{obj.name}" if comments else ""
            back.expressions(lambda rows, i=i, s=obj.sense, lab=label: np.asarray([f"O{i} {s}{lab}"], dtype=STR), columns, 1)
    if dual_init is not None:
        duals = np.asarray(dual_init, dtype=float)[lay.con_perm]
        rows = np.flatnonzero(duals)
        back.pairs("d", rows, duals[rows])
    rows = np.flatnonzero(lay.var_init)
    back.pairs("x", rows, lay.var_init[rows])
    if model.n_cons:
        back.bounds("r", lay.con_lo, lay.con_hi, row_labels[: model.n_cons] if row_labels is not None else None)
    if model.n_vars:
        back.bounds("b", lay.var_lo, lay.var_hi, col_labels)
        counts = np.bincount(lay.jacobian.cols, minlength=model.n_vars)
        back.column_counts(np.cumsum(counts)[:-1])
    back.entries("J", lay.jacobian)
    back.entries("G", lay.gradients)


def _text_headers(key: str, first: int, labels: np.ndarray | None, comments: bool) -> Callable[[slice], np.ndarray]:
    def headers(rows: slice) -> np.ndarray:
        text = np.strings.add(key, np.arange(rows.start + first, rows.stop + first).astype(STR))
        if comments and labels is not None:
            text = np.strings.add(np.strings.add(text, "\t#"), labels[rows.start + first: rows.stop + first])
        return text
    return headers


def write_nl(model: Model, stub: str | os.PathLike[str], binary: bool = False, comments: bool = False,
             names: bool = True, dual_init: np.ndarray | None = None) -> NLMap:
    """Write ``stub.nl`` (and ``stub.row``/``stub.col`` when ``names``) and return the position map."""
    stub_path = Path(stub)
    if stub_path.suffix == ".nl":
        stub_path = stub_path.with_suffix("")
    lay = layout(model)
    if dual_init is not None and np.shape(dual_init) != (model.n_cons,):
        raise ValueError(f"dual_init must have one value per constraint ({model.n_cons}), got shape {np.shape(dual_init)}")
    rows = np.asarray(row_names(model, lay), dtype=STR)
    cols = np.asarray(column_names(model), dtype=STR)[lay.var_perm]
    header = render_template("nl_header.j2", **header_counts(lay, model, binary, names))
    targets = {".nl": stub_path.with_suffix(".nl")}
    if names:
        targets[".row"] = stub_path.with_suffix(".row")
        targets[".col"] = stub_path.with_suffix(".col")
    temps = {k: p.with_name(f".{p.name}.{os.getpid()}.tmp") for k, p in targets.items()}
    try:
        with open(temps[".nl"], "wb") as out:
            out.write(header.encode("ascii"))
            if binary:
                back: _Text | _Binary = _Binary(out, lay.var_rank)
            else:
                var_tokens = np.strings.add("v", lay.var_rank.astype(STR))
                if comments:
                    var_tokens = np.strings.add(np.strings.add(var_tokens, "\t#"), np.asarray(column_names(model), dtype=STR))
                back = _Text(out, var_tokens, comments)
            _write_body(back, model, lay, binary, comments, rows if comments else None, cols if comments else None, dual_init)
        if names:
            for key, labels in ((".row", rows), (".col", cols)):
                with open(temps[key], "w", encoding="ascii") as out:
                    if len(labels):
                        out.write("\n".join(labels.tolist()) + "\n")
        for key, path in targets.items():
            os.replace(temps[key], path)
    finally:
        for tmp in temps.values():
            if tmp.exists():
                tmp.unlink()
    return NLMap.from_layout(model, lay, targets[".nl"], targets.get(".row"), targets.get(".col"), binary)
