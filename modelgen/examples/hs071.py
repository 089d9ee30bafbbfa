"""Hock–Schittkowski problem 71, the example of Ipopt's own documentation (optimum 17.0140173)."""
from __future__ import annotations

import modelgen as mg


def build() -> mg.Model:
    """min x0·x3·(x0+x1+x2) + x2  s.t.  x0·x1·x2·x3 ≥ 25,  Σ x² = 40,  1 ≤ x ≤ 5."""
    m = mg.Model("hs071")
    x = m.var("x", 4, lb=1, ub=5, init=[1, 5, 5, 1])
    m.minimize(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    m.subject_to("product", x[0] * x[1] * x[2] * x[3] >= 25)
    m.subject_to("sphere", mg.sum(x ** 2) == 40)
    return m
