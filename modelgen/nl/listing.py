"""Any read .nl problem as readable algebra, with ``.row``/``.col`` names when they exist."""
from __future__ import annotations

import numpy as np

from ..templating import render_template
from .evaluate import postfix
from .names import read_names
from .opcodes import BY_CODE
from .reader import Node, NLProblem

_INFIX = {0: (" + ", 50), 1: (" - ", 50), 2: ("*", 60), 3: ("/", 60), 5: ("^", 80), 76: ("^", 80), 78: ("^", 80)}


def _number(value: float) -> str:
    value = float(value)
    return str(int(value)) if value == int(value) and abs(value) < 1e15 else repr(value)


def expression_text(node: Node, names: list[str]) -> str:
    """Infix text of an expression tree with the fewest parentheses that keep its meaning."""
    stack: list[tuple[str, int]] = []
    for token in postfix(node):
        if token[0] == "n":
            value = token[1]
            stack.append((_number(value), 100 if value >= 0 else 70))
        elif token[0] == "v":
            stack.append((names[token[1]], 100))
        else:
            code, nargs = token[1], len(token[2])
            args = stack[len(stack) - nargs:]
            del stack[len(stack) - nargs:]
            stack.append(_apply(code, args))
    return stack[0][0]


def _apply(code: int, args: list[tuple[str, int]]) -> tuple[str, int]:
    if code in _INFIX:
        symbol, prec = _INFIX[code]
        (a, pa), (b, pb) = args
        left = a if pa > prec or (pa == prec and code not in (5, 76, 78)) else f"({a})"
        right = b if pb > prec or (pb == prec and code in (0, 2)) else f"({b})"
        return f"{left}{symbol}{right}", prec
    if code == 16:
        a, pa = args[0]
        return (f"-{a}" if pa > 70 else f"-({a})"), 70
    if code == 77:
        a, pa = args[0]
        return (f"{a}^2" if pa > 80 else f"({a})^2"), 80
    if code == 54:
        return " + ".join(a if pa > 50 else f"({a})" for a, pa in args), 50
    return f"{BY_CODE[code].name}({', '.join(a for a, _ in args)})", 100


def _with_linear(nonlinear: str, terms: dict[int, float], names: list[str]) -> str:
    parts = [] if nonlinear == "0" else [nonlinear]
    for j, coef in sorted(terms.items()):
        if coef == 0:
            continue
        sign = "-" if coef < 0 else "+"
        size = abs(coef)
        term = names[j] if size == 1 else f"{_number(size)}*{names[j]}"
        parts.append(f"{sign} {term}" if parts else (f"-{term}" if coef < 0 else term))
    return " ".join(parts) if parts else "0"


def _bounds_text(lo: float, hi: float, body: str) -> str:
    if lo == hi:
        return f"{body} == {_number(lo)}"
    if np.isfinite(lo) and np.isfinite(hi):
        return f"{_number(lo)} <= {body} <= {_number(hi)}"
    if np.isfinite(lo):
        return f"{body} >= {_number(lo)}"
    if np.isfinite(hi):
        return f"{body} <= {_number(hi)}"
    return f"{body}  (free)"


def _names(problem: NLProblem) -> tuple[list[str], list[str], list[str], bool]:
    stub = problem.path.parent / problem.path.stem
    cols = read_names(f"{stub}.col")
    rows = read_names(f"{stub}.row")
    found = cols is not None or rows is not None
    n, m = problem.n_vars, problem.n_cons
    var_names = cols[:n] if cols and len(cols) >= n else [f"x{j}" for j in range(n)]
    var_names += [f"V{dv.index}" for dv in problem.defined]
    con_names = rows[:m] if rows and len(rows) >= m else [f"c{i}" for i in range(m)]
    obj_names = rows[m:m + problem.n_objs] if rows and len(rows) >= m + problem.n_objs else [f"obj{i}" for i in range(problem.n_objs)]
    return var_names, con_names, obj_names, found


def listing(problem: NLProblem, limit: int | None = None) -> str:
    """The whole problem as text: header statistics, objectives, constraints, defined variables, bounds."""
    names, con_names, obj_names, found = _names(problem)
    h = problem.header
    take = (lambda n: range(n)) if limit is None else (lambda n: range(min(n, limit)))
    objectives = [
        {"sense": "maximize" if problem.obj_sense[i] else "minimize", "name": obj_names[i],
         "text": _with_linear(expression_text(problem.obj_exprs[i], names), problem.gradients[i], names)}
        for i in take(problem.n_objs)
    ]
    constraints = [
        {"name": con_names[i], "text": _bounds_text(problem.con_lb[i], problem.con_ub[i],
                                                    _with_linear(expression_text(problem.con_exprs[i], names), problem.jacobian[i], names))}
        for i in take(problem.n_cons)
    ]
    defined = [
        {"name": names[dv.index], "text": _with_linear(expression_text(dv.expr, names), dict(dv.linear), names)}
        for dv in problem.defined[: limit if limit is not None else None]
    ]
    kinds = np.where(problem.var_binary, "binary", np.where(problem.var_integer, "integer", ""))
    bounds = [
        {"name": names[j], "text": _bounds_text(problem.var_lb[j], problem.var_ub[j], names[j]), "kind": kinds[j]}
        for j in take(problem.n_vars)
    ]
    initial = [{"name": names[j], "value": _number(problem.x0[j])} for j in np.flatnonzero(problem.x0_given)[: limit]]
    return render_template(
        "listing.txt.j2", path=str(problem.path), format="binary" if problem.binary else "text",
        name=problem.problem_name, header=h, names_found=found, objectives=objectives,
        constraints=constraints, defined=defined, bounds=bounds, initial=initial, limit=limit,
        n_defined=len(problem.defined), segments=problem.segment_counts,
        n_nonlinear_objs=h["nlo"], suffixes=_suffixes(problem, names, con_names, obj_names, limit),
        n_integer=int(problem.var_integer.sum()), n_binary=int(problem.var_binary.sum()),
    )


def _suffixes(problem: NLProblem, names: list[str], con_names: list[str], obj_names: list[str],
              limit: int | None) -> list[dict[str, object]]:
    """Each suffix with its target, kind and ``item = value`` entries (at most ``limit``)."""
    labels = {"var": names, "con": con_names, "obj": obj_names, "problem": ["problem"]}
    shown = slice(None, limit)
    out = []
    for (target, name), suffix in sorted(problem.suffixes.items()):
        out.append({"name": name, "target": target, "kind": "real" if suffix.real else "integer",
                    "count": len(suffix.index),
                    "entries": [f"{labels[target][i]} = {_number(v)}" for i, v in zip(suffix.index[shown], suffix.values[shown])]})
    return out
