"""The .nl operator table, shared by the writer, the reader, the evaluator and the listing.

Codes are those of the AMPL Solver Library (``opcode.hd``); only operators a smooth NLP can contain
are supported, and every other code is named so that errors can say what was refused.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Operator:
    """One operator: its .nl code, our name, its arity (-1 for n-ary) and how a person writes it.

    ``smooth`` is False for the few non-smooth operators that the reader and the evaluator accept so
    that any file can be listed and evaluated; the writer never produces them.
    """

    code: int
    name: str
    arity: int
    symbol: str
    smooth: bool = True


SUPPORTED: tuple[Operator, ...] = (
    Operator(0, "add", 2, "+"),
    Operator(1, "sub", 2, "-"),
    Operator(2, "mul", 2, "*"),
    Operator(3, "div", 2, "/"),
    Operator(5, "pow", 2, "^"),
    Operator(15, "abs", 1, "abs"),
    Operator(16, "neg", 1, "-"),
    Operator(37, "tanh", 1, "tanh"),
    Operator(38, "tan", 1, "tan"),
    Operator(39, "sqrt", 1, "sqrt"),
    Operator(40, "sinh", 1, "sinh"),
    Operator(41, "sin", 1, "sin"),
    Operator(42, "log10", 1, "log10"),
    Operator(43, "log", 1, "log"),
    Operator(44, "exp", 1, "exp"),
    Operator(45, "cosh", 1, "cosh"),
    Operator(46, "cos", 1, "cos"),
    Operator(47, "atanh", 1, "atanh"),
    Operator(48, "atan2", 2, "atan2"),
    Operator(49, "atan", 1, "atan"),
    Operator(50, "asinh", 1, "asinh"),
    Operator(51, "asin", 1, "asin"),
    Operator(52, "acosh", 1, "acosh"),
    Operator(53, "acos", 1, "acos"),
    Operator(54, "sumlist", -1, "sum"),
    Operator(76, "pow_const", 2, "^"),
    Operator(77, "square", 1, "^2"),
    Operator(78, "pow_base", 2, "^"),
    Operator(11, "min", -1, "min", smooth=False),
    Operator(12, "max", -1, "max", smooth=False),
    Operator(13, "floor", 1, "floor", smooth=False),
    Operator(14, "ceil", 1, "ceil", smooth=False),
)

UNSUPPORTED_NAMES: dict[int, str] = {
    4: "rem", 6: "less", 20: "or", 21: "and",
    22: "lt", 23: "le", 24: "eq", 28: "ge", 29: "gt", 30: "ne", 34: "not", 35: "if-then-else",
    55: "intdiv", 56: "precision", 57: "round", 58: "trunc", 59: "count", 60: "numberof",
    61: "numberofs", 65: "if-then-else (symbolic)", 70: "and-list", 71: "or-list",
    72: "implies", 73: "iff", 74: "alldiff", 75: "somesame", 64: "plterm (piecewise linear)",
}

BY_CODE: dict[int, Operator] = {op.code: op for op in SUPPORTED}
BY_NAME: dict[str, Operator] = {op.name: op for op in SUPPORTED}
UNARY_NAMES: frozenset[str] = frozenset(op.name for op in SUPPORTED if op.arity == 1)


def describe(code: int) -> str:
    """A readable name for any operator code, supported or not."""
    if code in BY_CODE:
        return BY_CODE[code].name
    return UNSUPPORTED_NAMES.get(code, f"unknown operator {code}")
