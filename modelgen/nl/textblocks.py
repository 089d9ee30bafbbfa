"""Fast text formatting for the .nl writer: millions of short lines without a Python string each.

A *block* is a byte matrix with one row per record plus a mask of the bytes that count. Blocks of
the same records are placed side by side and the masked bytes, read row by row, are the text.
Integers are formatted by digit arithmetic, numbers through their (few) distinct values, so the
cost per line is a handful of vectorised operations.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

Block = tuple[np.ndarray, np.ndarray]
SMALL = 64  # below this many records, formatting value by value beats the vectorised paths  # (uint8 matrix (n, w), bool mask (n, w) or (1, w))
STR = np.dtypes.StringDType()


def const_block(text: str, n: int) -> Block:
    """The same text in every record (one row, broadcast when blocks are joined)."""
    return _const(text)


@lru_cache(maxsize=4096)
def _const(text: str) -> Block:
    raw = np.frombuffer(text.encode("ascii"), dtype=np.uint8)[None, :]
    return raw, np.ones(raw.shape, dtype=bool)


_FOUR_DIGITS = np.frombuffer("".join(f"{i:04d}" for i in range(10000)).encode("ascii"), dtype=np.uint8).reshape(10000, 4)


def int_block(values: np.ndarray) -> Block:
    """Decimal digits of non-negative integers, right-aligned, four digits per table lookup."""
    values = np.asarray(values, dtype=np.int64).reshape(-1)
    if values.size and int(values.min()) < 0:
        raise ValueError("int_block formats non-negative integers only")
    top = int(values.max(initial=0))
    width = max(1, len(str(top)))
    groups = -(-width // 4)
    rest = values.astype(np.uint32) if top < 2**32 else values
    parts = []
    for _ in range(groups):
        rest, low = np.divmod(rest, 10000)
        parts.append(_FOUR_DIGITS[low])
    matrix = np.hstack(parts[::-1])[:, 4 * groups - width:]
    powers = 10 ** np.arange(width - 1, -1, -1, dtype=np.int64)
    significant = values[:, None] >= powers
    significant[:, -1] = True
    return matrix, significant


def text_block(strings: np.ndarray) -> Block:
    """Arbitrary ASCII strings, left-aligned."""
    strings = np.asarray(strings, dtype=STR).reshape(-1)
    length = np.strings.str_len(strings)
    width = max(1, int(length.max(initial=0)))
    matrix = strings.astype(f"S{width}").view(np.uint8).reshape(len(strings), width)
    return matrix, np.arange(width) < length[:, None]


def take(block: Block, index: np.ndarray) -> Block:
    """Rows ``index`` of a block (a table of formatted values looked up per record)."""
    matrix, mask = block
    return matrix[index], mask[index] if mask.shape[0] > 1 else mask


def split(block: Block, n: int) -> list[Block]:
    """A block of ``k·n`` records (``k`` columns stacked one after another) as ``k`` blocks of ``n``."""
    matrix, mask = block
    parts = len(matrix) // n if n else 0
    if mask.shape[0] == 1:
        return [(matrix[i * n:(i + 1) * n], mask) for i in range(parts)]
    return [(matrix[i * n:(i + 1) * n], mask[i * n:(i + 1) * n]) for i in range(parts)]


def number_strings(values: np.ndarray) -> np.ndarray:
    """Shortest round-trip text of each value; integral values without a trailing '.0'."""
    values = np.asarray(values, dtype=float)
    integral = (values == np.round(values)) & (np.abs(values) < 2.0**53)
    text = values.astype(STR)
    if integral.any():
        text[integral] = values[integral].astype(np.int64).astype(STR)
    return text


def number_block(values: np.ndarray) -> Block:
    """Numbers as text: integral ones by digit arithmetic, others through their distinct values."""
    values = np.asarray(values, dtype=float).reshape(-1)
    n = len(values)
    if n <= SMALL:
        return text_block(number_strings(values))
    integral = (values == np.round(values)) & (np.abs(values) < 1e15)
    blocks = []
    if integral.any():
        whole = np.where(integral, np.abs(values), 0).astype(np.int64)
        blocks += [masked(const_block("-", n), integral & (values < 0)), masked(int_block(whole), integral)]
    if not integral.all():
        rest = ~integral
        unique, inverse = np.unique(values[rest], return_inverse=True)
        index = np.zeros(n, dtype=np.int64)
        index[rest] = inverse.reshape(-1)
        blocks.append(masked(take(text_block(number_strings(unique)), index), rest))
    return stack(blocks, n)


def stack(blocks: list[Block], n: int) -> Block:
    """One block made of ``blocks`` side by side (single-row blocks repeat for every record)."""
    width = sum(m.shape[1] for m, _ in blocks)
    matrix = np.empty((n, width), dtype=np.uint8)
    mask = np.empty((n, width), dtype=bool)
    at = 0
    for m, k in blocks:
        w = m.shape[1]
        matrix[:, at:at + w] = m
        mask[:, at:at + w] = k
        at += w
    return matrix, mask


def masked(block: Block, keep: np.ndarray) -> Block:
    """The block with records where ``keep`` is False emptied."""
    matrix, mask = block
    return matrix, mask & keep[:, None]


def join(blocks: list[Block], n: int) -> bytes:
    """Records made of ``blocks`` side by side, as bytes."""
    if n == 0:
        return b""
    matrix, mask = stack(blocks, n)
    return matrix[mask].tobytes()
