"""A deliberately small, independent .nl writer for driver tests: hand-written prefix expressions with any
opcode (modelgen's writer only emits what modelgen models contain), V segments used in several places,
ranges, equalities, maximisation, initial duals, suffixes, and both the text and the binary format.

Expressions are lists of tokens in prefix order: ``("o", code)``, ``("sum", count)`` (opcode 54 with its
operand count), ``("v", index)`` and ``("n", value)``.  ``parse("o2 v0 n3")`` builds such a list from a
compact string form (``o54:3`` for a three-operand sumlist).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field


def parse(text: str) -> list[tuple]:
    toks = []
    for w in text.split():
        if w.startswith("o54:"):
            toks.append(("sum", int(w[4:])))
        elif w[0] == "o":
            toks.append(("o", int(w[1:])))
        elif w[0] == "v":
            toks.append(("v", int(w[1:])))
        elif w[0] == "n":
            toks.append(("n", float(w[1:])))
        else:
            raise ValueError(w)
    return toks


@dataclass
class Row:
    expr: list[tuple]                      # nonlinear part ([] = linear only)
    lin: dict[int, float] = field(default_factory=dict)
    lo: float = -math.inf
    hi: float = math.inf


@dataclass
class NLSpec:
    name: str
    n: int
    lb: list[float]
    ub: list[float]
    x0: dict[int, float]
    cons: list[Row]
    obj: Row | None = None
    maximize: bool = False
    defvars: list[tuple[dict[int, float], list[tuple]]] = field(default_factory=list)   # (linear, expr)
    duals: dict[int, float] = field(default_factory=dict)
    suffix: bool = False


def _vars_in(toks, spec, seen=None):
    out = set()
    for t in toks:
        if t[0] == "v":
            if t[1] < spec.n:
                out.add(t[1])
            else:
                lin, ex = spec.defvars[t[1] - spec.n]
                out |= set(lin) | _vars_in(ex, spec)
    return out


def _bound(lo, hi):
    if lo == hi:
        return 4, [lo]
    if lo == -math.inf and hi == math.inf:
        return 3, []
    if lo == -math.inf:
        return 1, [hi]
    if hi == math.inf:
        return 2, [lo]
    return 0, [lo, hi]


def write(spec: NLSpec, path, binary: bool = False) -> list[int]:
    """Writes the file; returns the byte offsets at which segments start (for truncation tests)."""
    n, m = spec.n, len(spec.cons)
    nobj = 1 if spec.obj is not None else 0
    nlc = sum(1 for r in spec.cons if r.expr)
    rows_vars = [sorted(_vars_in(r.expr, spec) | set(r.lin)) for r in spec.cons]
    obj_vars = sorted(_vars_in(spec.obj.expr, spec) | set(spec.obj.lin)) if nobj else []
    nzc = sum(len(v) for v in rows_vars)
    nranges = sum(1 for r in spec.cons if _bound(r.lo, r.hi)[0] == 0)
    neqns = sum(1 for r in spec.cons if _bound(r.lo, r.hi)[0] == 4)
    nv = len(spec.defvars)
    header = (
        f"{'b' if binary else 'g'}3 1 1 0\t# problem {spec.name}\n"
        f" {n} {m} {nobj} {nranges} {neqns}\t# vars, constraints, objectives, ranges, eqns\n"
        f" {nlc} {1 if nobj and spec.obj.expr else 0}\t# nonlinear constraints, objectives\n"
        " 0 0\t# network constraints: nonlinear, linear\n"
        f" {n} {n} {n}\t# nonlinear vars in constraints, objectives, both\n"
        " 0 0 1 1\t# linear network variables; functions; arith, flags\n"
        " 0 0 0 0 0\t# discrete variables: binary, integer, nonlinear (b,c,o)\n"
        f" {nzc} {len(obj_vars)}\t# nonzeros in Jacobian, gradients\n"
        " 0 0\t# max name lengths: constraints, variables\n"
        f" {nv} 0 0 0 0\t# common exprs: b,c,o,c1,o1\n"
    )
    out = bytearray(header.encode())
    seg_starts: list[int] = []

    if binary:
        def key(c):
            out.extend(c.encode())

        def i32(v):
            out.extend(struct.pack("<i", v))

        def f64(v):
            out.extend(struct.pack("<d", v))

        def end():
            pass
    else:
        line: list[str] = []

        def key(c):
            line.append(c)

        def _sep():
            return "" if len(line) == 1 and len(line[0]) == 1 else " "

        def i32(v):
            line.append(_sep() + str(v))

        def f64(v):
            line.append(_sep() + repr(float(v)))

        def end():
            out.extend(("".join(line) + "\n").encode())
            line.clear()

    def expr(toks):
        for t in toks:
            if t[0] == "o":
                key("o"); i32(t[1]); end()
            elif t[0] == "sum":
                key("o"); i32(54)
                if binary:
                    i32(t[1])
                else:
                    end(); line.append(str(t[1]))
                end()
            elif t[0] == "v":
                key("v"); i32(t[1]); end()
            else:
                key("n"); f64(t[1]); end()

    def lin(items):
        for j, a in items:
            if binary:
                i32(j); f64(a)
            else:
                line.append(f"{j} {float(a)!r}"); end()

    for k, (lin_d, ex) in enumerate(spec.defvars):
        seg_starts.append(len(out))
        if binary:
            key("V"); i32(n + k); i32(len(lin_d)); i32(0)
        else:
            line.append(f"V{n + k} {len(lin_d)} 0"); end()
        lin(sorted(lin_d.items()))
        expr(ex)
    for i, r in enumerate(spec.cons):
        seg_starts.append(len(out))
        key("C"); i32(i); end()
        expr(r.expr or [("n", 0.0)])
    if nobj:
        seg_starts.append(len(out))
        if binary:
            key("O"); i32(0); i32(1 if spec.maximize else 0)
        else:
            line.append(f"O0 {1 if spec.maximize else 0}"); end()
        expr(spec.obj.expr or [("n", 0.0)])
    if spec.duals:
        seg_starts.append(len(out))
        if binary:
            key("d"); i32(len(spec.duals))
        else:
            line.append(f"d{len(spec.duals)}"); end()
        lin(sorted(spec.duals.items()))
    if spec.x0:
        seg_starts.append(len(out))
        if binary:
            key("x"); i32(len(spec.x0))
        else:
            line.append(f"x{len(spec.x0)}"); end()
        lin(sorted(spec.x0.items()))

    def bounds(seg, pairs):
        seg_starts.append(len(out))
        key(seg); end()
        for lo, hi in pairs:
            code, vals = _bound(lo, hi)
            if binary:
                out.extend(str(code).encode())
                for v in vals:
                    f64(v)
            else:
                line.append(" ".join([str(code)] + [repr(float(v)) for v in vals])); end()

    if m:
        bounds("r", [(r.lo, r.hi) for r in spec.cons])
    bounds("b", list(zip(spec.lb, spec.ub)))
    if m:
        counts = [0] * n
        for vs in rows_vars:
            for j in vs:
                counts[j] += 1
        seg_starts.append(len(out))
        if binary:
            key("k"); i32(n - 1)
        else:
            line.append(f"k{n - 1}"); end()
        cum = 0
        for j in range(n - 1):
            cum += counts[j]
            if binary:
                i32(cum)
            else:
                line.append(str(cum)); end()
        for i, (r, vs) in enumerate(zip(spec.cons, rows_vars)):
            seg_starts.append(len(out))
            if binary:
                key("J"); i32(i); i32(len(vs))
            else:
                line.append(f"J{i} {len(vs)}"); end()
            lin([(j, r.lin.get(j, 0.0)) for j in vs])
    if nobj:
        seg_starts.append(len(out))
        if binary:
            key("G"); i32(0); i32(len(obj_vars))
        else:
            line.append(f"G0 {len(obj_vars)}"); end()
        lin([(j, spec.obj.lin.get(j, 0.0)) for j in obj_vars])
    if spec.suffix:   # a real-valued variable suffix (read and ignored by the driver)
        seg_starts.append(len(out))
        if binary:
            key("S"); i32(4); i32(2); i32(7); out.extend(b"scaling")
            i32(0); f64(2.0); i32(1); f64(0.5)
        else:
            line.append("S4 2 scaling"); end()
            line.append("0 2.0"); end()
            line.append("1 0.5"); end()
    with open(path, "wb") as fh:
        fh.write(bytes(out))
    return seg_starts


_UNARY = {15: abs, 16: lambda a: -a, 37: math.tanh, 38: math.tan, 39: math.sqrt, 40: math.sinh, 41: math.sin,
          42: math.log10, 43: math.log, 44: math.exp, 45: math.cosh, 46: math.cos, 47: math.atanh, 49: math.atan,
          50: math.asinh, 51: math.asin, 52: math.acosh, 53: math.acos, 77: lambda a: a * a}
_BINARY = {0: lambda a, b: a + b, 1: lambda a, b: a - b, 2: lambda a, b: a * b, 3: lambda a, b: a / b,
           5: lambda a, b: a ** b, 48: math.atan2, 76: lambda a, b: a ** b, 78: lambda a, b: a ** b}


def evaluate(spec: NLSpec, x) -> tuple[float | None, list[float]]:
    """Plain-Python values of the objective and the constraint bodies at x (an independent check)."""
    cache: dict[int, float] = {}

    def ev(toks):
        pos = 0

        def rec():
            nonlocal pos
            t = toks[pos]
            pos += 1
            if t[0] == "n":
                return t[1]
            if t[0] == "v":
                if t[1] < spec.n:
                    return x[t[1]]
                k = t[1] - spec.n
                if k not in cache:
                    lin, ex = spec.defvars[k]
                    cache[k] = sum(a * x[j] for j, a in lin.items()) + ev(ex)
                return cache[k]
            if t[0] == "sum":
                return sum(rec() for _ in range(t[1]))
            if t[1] in _UNARY:
                return _UNARY[t[1]](rec())
            a = rec()
            b = rec()
            return _BINARY[t[1]](a, b)
        return rec() if toks else 0.0

    def row(r):
        return ev(r.expr) + sum(a * x[j] for j, a in r.lin.items())
    f = row(spec.obj) if spec.obj is not None else None
    return f, [row(r) for r in spec.cons]


# --------------------------------------------------------------------------- operator coverage problems
# x0 in [0.2, 0.8] (asin, acos, atanh), x1 in [1.5, 3] (acosh, log, sqrt), x2 in [-2, 2], x3 in [0.5, 2],
# x4 in [-1, 1], x5 in [1, 2]; every supported opcode occurs; V6, V7 are used in several places.
def coverage_spec(maximize: bool = False) -> NLSpec:
    n = 6
    P = parse
    big = 1e3
    defvars = [
        ({0: 0.5, 2: 3.0}, P("o2 v0 v1")),                        # V6 = 0.5 x0 + 3 x2 + x0 x1
        ({}, P("o0 o5 v6 n2 o41 v6")),                             # V7 = V6^2 + sin(V6)
    ]
    cons = [
        Row(P("o0 o2 o41 v2 o46 v3 o38 o3 v4 n2"), {}, -big, big),                         # sin cos tan
        Row(P("o1 o0 o40 v4 o45 v2 o37 o2 v3 v2"), {5: 1.0}, -big, big),                   # sinh cosh tanh
        Row(P("o54:4 o51 v0 o53 o2 v0 v0 o49 v2 o47 o1 v0 n0.1"), {}, -big, big),          # asin acos atan atanh
        Row(P("o54:4 o50 v2 o52 v1 o42 o2 v1 v5 o43 v3"), {0: 2.0}, -big, big),            # asinh acosh log10 log
        Row(P("o54:3 o39 v1 o44 v4 o15 o1 v2 n5"), {}, -big, big),                         # sqrt exp abs
        Row(P("o54:7 o5 v1 v3 o5 n2 v4 o5 v5 n2.5 o77 v2 o76 v3 n3 o48 v4 v5 o3 v2 v5"), {}, -big, big),
        Row(P("o0 o2 v6 v7 o16 o44 o3 v6 n10"), {3: -1.0}, -big, big),                    # V6, V7 shared
        Row(P("o54:3 v7 o2 n3 v6 o78 n1.5 v3"), {}, -big, 50.0),                          # V again, cpow
        Row(P("o2 v1 v5"), {0: 1.0}, 3.0, 3.0),                                           # equality (feasible)
        Row([], {0: 1.0, 1: 1.0, 2: 1.0}, -10.0, 10.0),                                    # linear range
    ]
    obj = Row(P("o54:4 o5 o1 v0 n0.5 n2 o5 o1 v1 n2 n2 o2 v7 v3 o16 o2 v4 v2"), {5: 0.25, 2: -1.0})
    if maximize:
        obj = Row([("o", 16)] + obj.expr, {k: -v for k, v in obj.lin.items()})
    return NLSpec(
        name="opcover" + ("max" if maximize else ""), n=n,
        lb=[0.2, 1.5, -2.0, 0.5, -1.0, 1.0], ub=[0.8, 3.0, 2.0, 2.0, 1.0, 2.0],
        x0={0: 0.5, 1: 2.0, 2: 0.3, 3: 1.2, 4: 0.1, 5: 1.25},
        cons=cons, obj=obj, maximize=maximize, defvars=defvars,
        duals={0: 0.0, 8: 0.5}, suffix=True,
    )


def hand_dual_spec() -> NLSpec:
    """min x0^2 + x1^2  s.t.  c0: x0 + x1 >= 2 (dual 2 in AMPL's convention: the optimum 2 - ... grows
    by 2 per unit of right-hand side), c1: x0 - x1 = 0 (dual 0).  Optimum x = (1, 1), f = 2."""
    return NLSpec(name="handdual", n=2, lb=[-math.inf] * 2, ub=[math.inf] * 2, x0={0: 3.0, 1: -1.0},
                  cons=[Row([], {0: 1.0, 1: 1.0}, 2.0, math.inf), Row([], {0: 1.0, 1: -1.0}, 0.0, 0.0)],
                  obj=Row(parse("o0 o5 v0 n2 o5 v1 n2")))


def hand_dual_max_spec() -> NLSpec:
    """max -(x0^2 + x1^2) s.t. x0 + x1 >= 2: optimum -2; d(opt)/d(rhs) = -2, so AMPL's dual is -2."""
    return NLSpec(name="handdualmax", n=2, lb=[-math.inf] * 2, ub=[math.inf] * 2, x0={0: 3.0, 1: -1.0},
                  cons=[Row([], {0: 1.0, 1: 1.0}, 2.0, math.inf)],
                  obj=Row(parse("o16 o0 o5 v0 n2 o5 v1 n2")), maximize=True)


def hs071_max_spec() -> NLSpec:
    """HS071 stated as max -(x0 x3 (x0 + x1 + x2) + x2): Ipopt minimises the same function, so its
    iterates and multipliers are those of hs071; every variable has both bounds 1 <= x <= 5."""
    return NLSpec(name="hs071max", n=4, lb=[1.0] * 4, ub=[5.0] * 4, x0={0: 1.0, 1: 5.0, 2: 5.0, 3: 1.0},
                  cons=[Row(parse("o2 o2 o2 v0 v1 v2 v3"), {}, 25.0, math.inf),
                        Row(parse("o54:4 o5 v0 n2 o5 v1 n2 o5 v2 n2 o5 v3 n2"), {}, 40.0, 40.0)],
                  obj=Row(parse("o16 o0 o2 o2 v0 v3 o54:3 v0 v1 v2 v2")), maximize=True)


def _unconstrained_header(n: int, nz_grad: int) -> str:
    return (f"g3 1 1 0\n {n} 0 1 0 0\n 0 1\n 0 0\n 0 {n} 0\n 0 0 0 1\n 0 0 0 0 0\n 0 {nz_grad}\n 0 0\n"
            " 0 0 0 0 0\n")


def write_sum_of_squares(path, n: int) -> None:
    """min sum x_i^2 + sum x_i over n free variables as one sumlist: a large text file that is quick to
    write (written directly, not through NLSpec); reading and set-up take about 1 s per million variables."""
    body = ["O0 0\no54\n", f"{n}\n", "".join(f"o5\nv{i}\nn2\n" for i in range(n)), "b\n", "3\n" * n,
            f"G0 {n}\n", "".join(f"{i} 1\n" for i in range(n))]
    with open(path, "w") as fh:
        fh.write(_unconstrained_header(n, n) + "".join(body))


def write_dense_square(path, n: int) -> None:
    """min (sum x_i)^2 + sum x_i from x0 = (1, 0, ...): one term in n variables, so the Hessian is dense. A
    small file whose evaluator set-up (n^2/2 Hessian entries) and KKT factorizations each take seconds
    for n in the thousands, with no call back into the driver meanwhile."""
    body = ["O0 0\no5\no54\n", f"{n}\n", "".join(f"v{i}\n" for i in range(n)), "n2\n", "x1\n0 1\n", "b\n",
            "3\n" * n, f"G0 {n}\n", "".join(f"{i} 1\n" for i in range(n))]
    with open(path, "w") as fh:
        fh.write(_unconstrained_header(n, n) + "".join(body))
