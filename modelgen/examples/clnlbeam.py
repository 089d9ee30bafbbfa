"""The clamped elastic beam (``clnlbeam``) of JuMP's benchmark set: a discretised optimal control.

    min  Σ_{i<N} h/2·(u[i+1]² + u[i]²) + α·h/2·(cos t[i+1] + cos t[i])
    s.t. x[i+1] − x[i] = h/2·(sin t[i+1] + sin t[i]),   t[i+1] − t[i] = h/2·(u[i+1] + u[i]),
         −1 ≤ t ≤ 1,  −0.05 ≤ x ≤ 0.05,  h = 1/N,  α = 350,

over the N + 1 grid points i = 1 … N + 1 (0 … N here), started at t = x = 0.05·cos(i·h), u = 0.01.
"""
from __future__ import annotations

import numpy as np

import modelgen as mg

ALPHA = 350.0


def build(n: int = 5000) -> mg.Model:
    """The beam on ``n`` intervals: 3(n + 1) variables and 2n equality constraints."""
    h = 1.0 / n
    start = 0.05 * np.cos(np.arange(1, n + 2) * h)
    m = mg.Model("clnlbeam")
    t = m.var("t", n + 1, lb=-1.0, ub=1.0, init=start)
    x = m.var("x", n + 1, lb=-0.05, ub=0.05, init=start)
    u = m.var("u", n + 1, init=0.01)
    m.minimize(mg.sum(0.5 * h * (u[1:] ** 2 + u[:-1] ** 2) + 0.5 * ALPHA * h * (mg.cos(t[1:]) + mg.cos(t[:-1]))))
    m.subject_to("cons1", x[1:] - x[:-1] - 0.5 * h * (mg.sin(t[1:]) + mg.sin(t[:-1])) == 0)
    m.subject_to("cons2", t[1:] - t[:-1] - 0.5 * h * u[1:] - 0.5 * h * u[:-1] == 0)
    return m
