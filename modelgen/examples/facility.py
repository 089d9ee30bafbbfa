"""The facility location problem (``facility``) of JuMP's benchmark set: place F facilities in the
unit square so that the farthest point of a (G + 1) × (G + 1) grid is as close as possible to the
facility it is assigned to (a mixed-integer second-order-cone problem).

    min  d
    s.t. Σ_f z[i,j,f] = 1,                      s[i,j,f] = d + M·(1 − z[i,j,f]),
         r[i,j,f,0] = i/G − y[f,0],             r[i,j,f,1] = j/G − y[f,1],
         r[i,j,f,0]² + r[i,j,f,1]² ≤ s[i,j,f]²,
         0 ≤ y ≤ 1,  z binary,  s ≥ 0,  M = 2·1.414.
"""
from __future__ import annotations

import numpy as np

import modelgen as mg

BIG_M = 2 * 1.414


def build(g: int = 25, f: int | None = None) -> mg.Model:
    """A grid of ``g`` intervals per side and ``f`` facilities (default ``g``)."""
    f = g if f is None else f
    m = mg.Model("facility")
    d = m.var("d")
    y = m.var("y", (f, 2), lb=0.0, ub=1.0)
    z = m.var("z", (g + 1, g + 1, f), binary=True)
    s = m.var("s", (g + 1, g + 1, f), lb=0.0)
    r = m.var("r", (g + 1, g + 1, f, 2))
    grid = np.arange(g + 1) / g
    m.minimize(1.0 * d)
    m.subject_to("assmt", mg.sum(z, axis=2) == 1)
    m.subject_to("quadrhs", s == d + BIG_M * (1 - z))
    m.subject_to("quaddistk1", r[..., 0] == grid[:, None, None] - y[:, 0])
    m.subject_to("quaddistk2", r[..., 1] == grid[None, :, None] - y[:, 1])
    m.subject_to("quaddist", r[..., 0] ** 2 + r[..., 1] ** 2 <= s ** 2)
    return m
