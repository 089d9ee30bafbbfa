"""Small models written with the modelgen API, with known optima, shared by the .nl tests.

Each builder returns ``(model, optimum)``; the optima are the literature values of the
Hock–Schittkowski collection (Hock & Schittkowski 1981; Schittkowski 1987).
"""
from __future__ import annotations

import numpy as np

import modelgen as mg
from modelgen.examples import hs071 as examples_hs071


def hs071():
    return examples_hs071.build(), 17.0140172891


def hs035():
    m = mg.Model("hs035")
    x = m.var("x", 3, lb=0, init=0.5)
    m.minimize(9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2
               + 2 * x[0] * x[1] + 2 * x[0] * x[2])
    m.subject_to("c", x[0] + x[1] + 2 * x[2] <= 3)
    return m, 1.0 / 9.0


def hs006():
    m = mg.Model("hs006")
    x = m.var("x", 2, init=[-1.2, 1.0])
    m.minimize((1 - x[0]) ** 2)
    m.subject_to("c", 10 * (x[1] - x[0] ** 2) == 0)
    return m, 0.0


def hs010():
    m = mg.Model("hs010")
    x = m.var("x", 2, init=[-10, 10])
    m.minimize(x[0] - x[1])
    m.subject_to("c", -3 * x[0] ** 2 + 2 * x[0] * x[1] - x[1] ** 2 + 1 >= 0)
    return m, -1.0


def hs076():
    m = mg.Model("hs076")
    x = m.var("x", 4, lb=0, init=0.5)
    m.minimize(x[0] ** 2 + 0.5 * x[1] ** 2 + x[2] ** 2 + 0.5 * x[3] ** 2 - x[0] * x[2] + x[2] * x[3]
               - x[0] - 3 * x[1] + x[2] - x[3])
    a = np.array([[1, 2, 1, 1], [3, 1, 2, -1], [0, 1, 4, 0]], dtype=float)
    m.subject_to("lin", mg.dot(a[:2], x), ub=[5, 4])
    m.subject_to("lin3", mg.dot(a[2:], x) >= 1.5)
    return m, -4.681818181


def maximize_concave():
    """max -(x-1)^2 - (y-2)^2 + 3 subject to a range on x + y: optimum 3 at (1, 2)."""
    m = mg.Model("maxconcave")
    v = m.var("v", 2, lb=-10, ub=10)
    m.maximize(3 - (v[0] - 1) ** 2 - (v[1] - 2) ** 2)
    m.subject_to("range", v[0] + v[1], lb=0, ub=5)
    return m, 3.0


def every_function():
    """A model using every operator the writer emits, to check evaluation against other readers."""
    m = mg.Model("functions")
    x = m.var("x", 4, lb=0.2, ub=0.9, init=[0.3, 0.4, 0.5, 0.6])
    y = m.var("y", (3, 4), lb=-1, ub=1, init=0.1)
    p = np.linspace(0.5, 2.0, 4)
    m.minimize(mg.sum(mg.exp(x) * p) + mg.sum(y ** 2) + mg.sqrt(x[0]) / x[1])
    m.subject_to("trig", mg.sin(x) + mg.cos(y) - mg.tan(x * 0.5) + mg.atan(y) >= -10)
    m.subject_to("hyp", mg.tanh(y) * mg.log(x) + mg.abs(y - 0.1) ** 1.5 <= 10)
    m.subject_to("two", mg.atan2(y, x + 1) - y[0] * y[1] / (x + 2), lb=-5, ub=5)
    m.subject_to("neg", -(x[0] * x[1]) - 2 * x[2] ** 3 + x[3] == -1.0)
    m.subject_to("lin", mg.sum(y, axis=0) + x <= 3)
    return m


KNOWN_OPTIMA = {f.__name__: f for f in (hs071, hs035, hs006, hs010, hs076, maximize_concave)}


# Two discrete models whose headers AMPL wrote (see test_nl_integer.AMPL_HEADERS).
def ex1222() -> mg.Model:
    m = mg.Model("ex1222")
    x0 = m.var("x0", lb=0.2, ub=1, init=0.2)
    x1 = m.var("x1", lb=-2.22554, ub=-1, init=-1)
    b = m.var("b", binary=True)
    m.minimize(5 * (x0 - 0.5) ** 2 + 0.8 - 0.7 * b)
    m.subject_to("e1", -mg.exp(x0 - 0.2) - x1 <= 0)
    m.subject_to("e2", x1 + 1.1 * b <= -1)
    m.subject_to("e3", x0 - 1.2 * b <= 0)
    return m


def geartrain() -> mg.Model:
    m = mg.Model("geartrain")
    x = m.var("x", 4, lb=12, ub=60, integer=True, init=24)
    m.minimize((1 / 6.931 - x[0] * x[1] / (x[2] * x[3])) ** 2)
    return m


def network_flow():
    """Quadratic-cost flows on a small network, node balances as grouped sums over each node's own
    arcs (nodes of degree 1 to 4, one arc fixed, one variable used nowhere). The optimum comes from
    the KKT system of the equality-constrained QP in the remaining flows, solved with numpy."""
    tail = np.array([0, 0, 1, 1, 2, 3, 4, 2, 0])
    head = np.array([1, 2, 2, 3, 3, 4, 0, 4, 4])
    cost = np.array([1.0, 2.0, 0.5, 1.5, 1.0, 3.0, 2.5, 1.2, 0.8])
    supply = np.array([3.0, -1.0, 0.5, -1.5, -1.0])
    m = mg.Model("network")
    flow = m.var("flow", len(tail), lb=-10, ub=10, init=0.5)
    m.var("spare", 2, lb=0, ub=1, init=0.25)
    flow.fix(0.7, mask=np.arange(len(tail)) == 4)
    m.minimize(mg.sum(cost * flow ** 2))
    out_minus_in = mg.sum(flow, by=tail, size=5) - mg.sum(flow, by=head, size=5)
    m.subject_to("balance", out_minus_in[:-1] == supply[:-1])
    incidence = np.zeros((5, len(tail)))
    incidence[tail, np.arange(len(tail))] += 1
    incidence[head, np.arange(len(tail))] -= 1
    free = np.arange(len(tail)) != 4
    a, rhs = incidence[:-1, free], supply[:-1] - incidence[:-1, 4] * 0.7
    kkt = np.block([[np.diag(2 * cost[free]), a.T], [a, np.zeros((4, 4))]])
    solution = np.linalg.solve(kkt, np.concatenate([np.zeros(free.sum()), rhs]))
    optimum = float(cost[free] @ solution[:free.sum()] ** 2 + cost[4] * 0.7 ** 2)
    return m, optimum


def grouped_functions() -> mg.Model:
    """Grouped sums of nonlinear terms (an empty group among them), a sparse matrix times a
    nonlinear family, fixed variables inside nonlinear terms (folding some instances to numbers)
    and a variable used nowhere."""
    from scipy import sparse
    m = mg.Model("grouped")
    angle = m.var("angle", 6, lb=-0.5, ub=0.5, init=np.linspace(-0.2, 0.3, 6))
    volt = m.var("volt", 6, lb=0.9, ub=1.1, init=1.0)
    tap = m.var("tap", 7, lb=0.8, ub=1.2, init=1.0)
    m.var("unused", 3, init=2.0)
    tail = np.array([0, 0, 1, 2, 3, 3, 4])
    head = np.array([1, 2, 2, 3, 4, 0, 1])
    g = np.linspace(1.0, 2.2, 7)
    tap.fix(np.linspace(0.95, 1.05, 7), mask=[True, False, True, True, False, True, True])
    flow = volt[tail] * volt[head] * tap * g * mg.cos(angle[tail] - angle[head]) + tap ** 2 * mg.sin(tap)
    m.subject_to("balance", mg.sum(flow, by=tail, size=6) - mg.sum(0.5 * flow, by=head, size=6), lb=-5, ub=5)
    rows = sparse.csr_array(np.array([[1.0, 0, 2, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 3, 0, 0, 1, 1]]))
    m.subject_to("sparse", mg.dot(rows, mg.exp(angle) * volt) <= 10)
    m.minimize(mg.sum((volt - 1) ** 2) + mg.sum(tap * angle[tail] ** 2) + mg.sum(flow, by=np.zeros(7, dtype=int))[0])
    return m

