"""Text formatting for the .nl writer: millions of short lines without a Python string each.

A *block* describes the same part of many records: a tuple of fields, each constant text, integers,
numbers or strings, one value per record, optionally with a mask of the records that carry it.
Blocks are placed side by side, reindexed and split with array operations only; ``join`` hands the
fields to the compiled loop in ``_textformat.cpp``, which writes the records into one ``bytes``.
Numbers are written as the shortest text that reads back to the same double.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _textformat

STR = np.dtypes.StringDType()


@dataclass(frozen=True)
class Field:
    """One field of every record: ``kind`` 't' (text, the same in every record), 'i' (int64),
    'f' (float64) or 's' (fixed-width ASCII); ``mask`` marks the records that carry it (all if None)."""

    kind: str
    data: bytes | np.ndarray
    mask: np.ndarray | None = None

    def rows(self, index: np.ndarray | slice) -> Field:
        """The field over the records ``index`` of this one."""
        data = self.data if self.kind == "t" else self.data[index]
        return Field(self.kind, data, None if self.mask is None else self.mask[index])


Block = tuple[Field, ...]


def const_block(text: str, n: int) -> Block:
    """The same text in every record."""
    return (Field("t", text.encode("ascii")),)


def int_block(values: np.ndarray) -> Block:
    """Decimal integers."""
    return (Field("i", np.asarray(values, dtype=np.int64).reshape(-1)),)


def number_block(values: np.ndarray) -> Block:
    """Numbers, as the shortest text that reads back to the same double ("3", "0.1", "1e-12")."""
    return (Field("f", np.asarray(values, dtype=np.float64).reshape(-1)),)


def fixed_width(strings: np.ndarray) -> np.ndarray:
    """ASCII strings as fixed-width bytes, as wide as the longest (at least 1)."""
    strings = np.asarray(strings, dtype=STR).reshape(-1)
    return strings.astype(f"S{max(1, int(np.strings.str_len(strings).max(initial=0)))}")


def text_block(strings: np.ndarray) -> Block:
    """ASCII strings (names in comments)."""
    return (Field("s", fixed_width(strings)),)


def take(block: Block, index: np.ndarray) -> Block:
    """Records ``index`` of a block (a table of formatted values looked up per record)."""
    return tuple(f.rows(index) for f in block)


def split(block: Block, n: int) -> list[Block]:
    """A block of ``k·n`` records (``k`` columns stacked one after another) as ``k`` blocks of ``n``."""
    total = next((len(f.data) for f in block if f.kind != "t"), None)
    if total is None:
        total = next((len(f.mask) for f in block if f.mask is not None), 0)
    parts = total // n if n else 0
    return [take(block, slice(i * n, (i + 1) * n)) for i in range(parts)]


def stack(blocks: list[Block], n: int) -> Block:
    """One block made of ``blocks`` side by side."""
    return tuple(f for block in blocks for f in block)


def masked(block: Block, keep: np.ndarray) -> Block:
    """The block with records where ``keep`` is False emptied."""
    keep = np.asarray(keep, dtype=bool)
    return tuple(Field(f.kind, f.data, keep if f.mask is None else f.mask & keep) for f in block)


def join(blocks: list[Block], n: int) -> bytes:
    """Records made of ``blocks`` side by side, as bytes."""
    if n == 0:
        return b""
    fields = []
    for f in stack(blocks, n):
        data = f.data if f.kind == "t" else np.ascontiguousarray(f.data)
        mask = None if f.mask is None else np.ascontiguousarray(f.mask, dtype=np.uint8)
        width = data.dtype.itemsize if f.kind == "s" else 0
        fields.append((f.kind, data, mask, width))
    return _textformat.join(n, fields)


def number_strings(values: np.ndarray) -> list[str]:
    """The text ``number_block`` writes for each value."""
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    return join([number_block(values), const_block("\n", len(values))], len(values)).decode("ascii").split("\n")[:-1]
