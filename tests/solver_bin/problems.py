"""Classic test problems (Hock & Schittkowski 1981, and a few others) written with the modelgen API.

Each entry of PROBLEMS is a ``Classic`` with a builder returning a ``modelgen.Model`` and the optimum stated
in the literature (W. Hock, K. Schittkowski, *Test Examples for Nonlinear Programming Codes*, Lecture Notes
in Economics and Mathematical Systems 187, Springer 1981; the values below are the ones printed there and
repeated in Schittkowski's 2009 report "More test examples ..."). ``x_star`` is given where the minimiser
is unique and printed in the source, so primal values can be checked too.

These models are written as ``.nl`` by modelgen's writer: ``make_fixtures.py`` stores them under
``fixtures/`` (text and binary), and the tests rebuild them into a temporary folder and compare.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import modelgen as mg


@dataclass
class Classic:
    name: str
    build: Callable[[], "mg.Model"]
    f_star: float
    x_star: list[float] | None = None
    note: str = ""
    rtol: float = 1e-6
    atol: float = 1e-7
    tags: list[str] = field(default_factory=list)


def hs001():
    m = mg.Model("hs001")
    x = m.var("x", shape=2, init=[-2.0, 1.0])
    m.minimize(100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2)
    m.subject_to("x2lb", x[1] >= -1.5)
    return m


def hs006():
    m = mg.Model("hs006")
    x = m.var("x", shape=2, init=[-1.2, 1.0])
    m.minimize((1 - x[0]) ** 2)
    m.subject_to("c", 10 * (x[1] - x[0] ** 2) == 0)
    return m


def hs007():
    m = mg.Model("hs007")
    x = m.var("x", shape=2, init=[2.0, 2.0])
    m.minimize(mg.log(1 + x[0] ** 2) - x[1])
    m.subject_to("c", (1 + x[0] ** 2) ** 2 + x[1] ** 2 - 4 == 0)
    return m


def hs010():
    m = mg.Model("hs010")
    x = m.var("x", shape=2, init=[-10.0, 10.0])
    m.minimize(x[0] - x[1])
    m.subject_to("c", -3 * x[0] ** 2 + 2 * x[0] * x[1] - x[1] ** 2 + 1 >= 0)
    return m


def hs011():
    m = mg.Model("hs011")
    x = m.var("x", shape=2, init=[4.9, 0.1])
    m.minimize((x[0] - 5) ** 2 + x[1] ** 2 - 25)
    m.subject_to("c", -x[0] ** 2 + x[1] >= 0)
    return m


def hs014():
    m = mg.Model("hs014")
    x = m.var("x", shape=2, init=[2.0, 2.0])
    m.minimize((x[0] - 2) ** 2 + (x[1] - 1) ** 2)
    m.subject_to("eq", x[0] - 2 * x[1] + 1 == 0)
    m.subject_to("ell", -x[0] ** 2 / 4 - x[1] ** 2 + 1 >= 0)
    return m


def hs015():
    m = mg.Model("hs015")
    x = m.var("x", shape=2, init=[-2.0, 1.0])
    m.minimize(100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2)
    m.subject_to("c1", x[0] * x[1] >= 1)
    m.subject_to("c2", x[0] + x[1] ** 2 >= 0)
    m.subject_to("x1ub", x[0] <= 0.5)
    return m


def hs021():
    m = mg.Model("hs021")
    x = m.var("x", shape=2, lb=[2.0, -50.0], ub=[50.0, 50.0], init=[-1.0, -1.0])
    m.minimize(0.01 * x[0] ** 2 + x[1] ** 2 - 100)
    m.subject_to("c", 10 * x[0] - x[1] >= 10)
    return m


def hs028():
    m = mg.Model("hs028")
    x = m.var("x", shape=3, init=[-4.0, 1.0, 1.0])
    m.minimize((x[0] + x[1]) ** 2 + (x[1] + x[2]) ** 2)
    m.subject_to("c", x[0] + 2 * x[1] + 3 * x[2] - 1 == 0)
    return m


def hs035():
    m = mg.Model("hs035")
    x = m.var("x", shape=3, lb=0.0, init=0.5)
    m.minimize(9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2
               + 2 * x[0] * x[1] + 2 * x[0] * x[2])
    m.subject_to("c", x[0] + x[1] + 2 * x[2] <= 3)
    return m


def hs038():
    m = mg.Model("hs038")
    x = m.var("x", shape=4, lb=-10.0, ub=10.0, init=[-3.0, -1.0, -3.0, -1.0])
    m.minimize(100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2 + 90 * (x[3] - x[2] ** 2) ** 2 + (1 - x[2]) ** 2
               + 10.1 * ((x[1] - 1) ** 2 + (x[3] - 1) ** 2) + 19.8 * (x[1] - 1) * (x[3] - 1))
    return m


def hs039():
    m = mg.Model("hs039")
    x = m.var("x", shape=4, init=2.0)
    m.minimize(-x[0])
    m.subject_to("c1", x[1] - x[0] ** 3 - x[2] ** 2 == 0)
    m.subject_to("c2", x[0] ** 2 - x[1] - x[3] ** 2 == 0)
    return m


def hs040():
    m = mg.Model("hs040")
    x = m.var("x", shape=4, init=0.8)
    m.minimize(-x[0] * x[1] * x[2] * x[3])
    m.subject_to("c1", x[0] ** 3 + x[1] ** 2 - 1 == 0)
    m.subject_to("c2", x[0] ** 2 * x[3] - x[2] == 0)
    m.subject_to("c3", x[3] ** 2 - x[1] == 0)
    return m


def hs043():
    m = mg.Model("hs043")
    x = m.var("x", shape=4, init=0.0)
    m.minimize(x[0] ** 2 + x[1] ** 2 + 2 * x[2] ** 2 + x[3] ** 2 - 5 * x[0] - 5 * x[1] - 21 * x[2] + 7 * x[3])
    m.subject_to("c1", 8 - x[0] ** 2 - x[1] ** 2 - x[2] ** 2 - x[3] ** 2 - x[0] + x[1] - x[2] + x[3] >= 0)
    m.subject_to("c2", 10 - x[0] ** 2 - 2 * x[1] ** 2 - x[2] ** 2 - 2 * x[3] ** 2 + x[0] + x[3] >= 0)
    m.subject_to("c3", 5 - 2 * x[0] ** 2 - x[1] ** 2 - x[2] ** 2 - 2 * x[0] + x[1] + x[3] >= 0)
    return m


def hs071():
    m = mg.Model("hs071")
    x = m.var("x", shape=4, lb=1.0, ub=5.0, init=[1.0, 5.0, 5.0, 1.0])
    m.minimize(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    m.subject_to("prod", x[0] * x[1] * x[2] * x[3] >= 25)
    m.subject_to("sq", mg.sum(x ** 2) == 40)
    return m


def hs076():
    m = mg.Model("hs076")
    x = m.var("x", shape=4, lb=0.0, init=0.5)
    m.minimize(x[0] ** 2 + 0.5 * x[1] ** 2 + x[2] ** 2 + 0.5 * x[3] ** 2 - x[0] * x[2] + x[2] * x[3]
               - x[0] - 3 * x[1] + x[2] - x[3])
    m.subject_to("c1", -x[0] - 2 * x[1] - x[2] - x[3] + 5 >= 0)
    m.subject_to("c2", -3 * x[0] - x[1] - 2 * x[2] + x[3] + 4 >= 0)
    m.subject_to("c3", x[1] + 4 * x[2] - 1.5 >= 0)
    return m


def hs077():
    m = mg.Model("hs077")
    x = m.var("x", shape=5, init=2.0)
    m.minimize((x[0] - 1) ** 2 + (x[0] - x[1]) ** 2 + (x[2] - 1) ** 2 + (x[3] - 1) ** 4 + (x[4] - 1) ** 6)
    m.subject_to("c1", x[0] ** 2 * x[3] + mg.sin(x[3] - x[4]) - 2 * math.sqrt(2) == 0)
    m.subject_to("c2", x[1] + x[2] ** 4 * x[3] ** 2 - 8 - math.sqrt(2) == 0)
    return m


def hs078():
    m = mg.Model("hs078")
    x = m.var("x", shape=5, init=[-2.0, 1.5, 2.0, -1.0, -1.0])
    m.minimize(x[0] * x[1] * x[2] * x[3] * x[4])
    m.subject_to("c1", mg.sum(x ** 2) - 10 == 0)
    m.subject_to("c2", x[1] * x[2] - 5 * x[3] * x[4] == 0)
    m.subject_to("c3", x[0] ** 3 + x[1] ** 3 + 1 == 0)
    return m


def hs079():
    m = mg.Model("hs079")
    x = m.var("x", shape=5, init=2.0)
    m.minimize((x[0] - 1) ** 2 + (x[0] - x[1]) ** 2 + (x[1] - x[2]) ** 2 + (x[2] - x[3]) ** 4 + (x[3] - x[4]) ** 4)
    m.subject_to("c1", x[0] + x[1] ** 2 + x[2] ** 3 - 2 - 3 * math.sqrt(2) == 0)
    m.subject_to("c2", x[1] - x[2] ** 2 + x[3] + 2 - 2 * math.sqrt(2) == 0)
    m.subject_to("c3", x[0] * x[4] - 2 == 0)
    return m


def hs080():
    m = mg.Model("hs080")
    x = m.var("x", shape=5, lb=[-2.3, -2.3, -3.2, -3.2, -3.2], ub=[2.3, 2.3, 3.2, 3.2, 3.2],
              init=[-2.0, 2.0, 2.0, -1.0, -1.0])
    m.minimize(mg.exp(x[0] * x[1] * x[2] * x[3] * x[4]))
    m.subject_to("c1", mg.sum(x ** 2) - 10 == 0)
    m.subject_to("c2", x[1] * x[2] - 5 * x[3] * x[4] == 0)
    m.subject_to("c3", x[0] ** 3 + x[1] ** 3 + 1 == 0)
    return m


def hs035_max():
    """HS35 stated as a maximisation of the negated objective (tests the sense handling)."""
    m = mg.Model("hs035max")
    x = m.var("x", shape=3, lb=0.0, init=0.5)
    m.maximize(-(9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2
                 + 2 * x[0] * x[1] + 2 * x[0] * x[2]))
    m.subject_to("c", x[0] + x[1] + 2 * x[2] <= 3)
    return m


def rosen_range():
    """Rosenbrock with a two-sided (range) constraint 1.5 <= x1^2 + x2^2 <= 2: the unconstrained minimiser
    (1, 1) lies on the upper end of the range, so f* = 0 with the range active."""
    m = mg.Model("rosenrange")
    x = m.var("x", shape=2, init=[0.9, 0.9])
    m.minimize(100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2)
    m.subject_to("ring", x[0] ** 2 + x[1] ** 2, lb=1.5, ub=2.0)
    return m


PROBLEMS: list[Classic] = [
    Classic("hs001", hs001, 0.0, [1.0, 1.0]),
    Classic("hs006", hs006, 0.0, [1.0, 1.0]),
    Classic("hs007", hs007, -math.sqrt(3.0), [0.0, math.sqrt(3.0)]),
    Classic("hs010", hs010, -1.0, [0.0, 1.0]),
    Classic("hs011", hs011, -8.498464223, [1.2347728250533, 1.5246639294901],
            note="x* is the real root of 2 x1^3 + x1 - 5 = 0 (x2 = x1^2); the printed 1.234679 is a typo"),
    Classic("hs014", hs014, 9 - 2.875 * math.sqrt(7), [0.5 * (math.sqrt(7) - 1), 0.25 * (math.sqrt(7) + 1)]),
    Classic("hs015", hs015, 306.5, [0.5, 2.0]),
    Classic("hs021", hs021, -99.96, [2.0, 0.0]),
    Classic("hs028", hs028, 0.0, [0.5, -0.5, 0.5]),
    Classic("hs035", hs035, 1.0 / 9.0, [4.0 / 3, 7.0 / 9, 4.0 / 9]),
    Classic("hs038", hs038, 0.0, [1.0, 1.0, 1.0, 1.0]),
    Classic("hs039", hs039, -1.0, [1.0, 1.0, 0.0, 0.0]),
    Classic("hs040", hs040, -0.25, [2 ** (-1 / 3), 2 ** (-1 / 2), 2 ** (-11 / 12), 2 ** (-1 / 4)]),
    Classic("hs043", hs043, -44.0, [0.0, 1.0, 2.0, -1.0]),
    Classic("hs071", hs071, 17.0140173, [1.0, 4.7429994, 3.8211503, 1.3794082]),
    Classic("hs076", hs076, -4.681818181, [0.2727273, 2.090909, 0.0, 0.5454545]),
    Classic("hs077", hs077, 0.24150513, [1.166172, 1.182111, 1.380257, 1.506036, 0.6109203]),
    Classic("hs078", hs078, -2.91970041, [-1.717142, 1.595708, 1.827248, -0.7636429, -0.7636435]),
    Classic("hs079", hs079, 0.0787768209, [1.191127, 1.362603, 1.472818, 1.635017, 1.679081]),
    Classic("hs080", hs080, 0.0539498478, [-1.717143, 1.595709, 1.827247, -0.7636413, -0.7636450]),
    Classic("hs035max", hs035_max, -1.0 / 9.0, [4.0 / 3, 7.0 / 9, 4.0 / 9], note="HS35 as maximisation"),
    Classic("rosenrange", rosen_range, 0.0, [1.0, 1.0], note="range constraint at its upper end"),
]

BY_NAME = {p.name: p for p in PROBLEMS}
