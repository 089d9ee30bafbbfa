"""The boundary-controlled heat equation (``lqcp``) of JuMP's benchmark set: a linear-quadratic
optimal control on an (n + 1) × (n + 1) grid of states y[i, j] (time i, space j) and controls u[i].

    min  dx/4·((y[n,0] − ŷ0)² + 2·Σ_{0<j<n} (y[n,j] − ŷj)² + (y[n,n] − ŷn)²) + a·dt/4·(2·Σ_{0<i<n} u[i]² + u[n]²)
    s.t. (y[i+1,j] − y[i,j]) / dt = (Δy[i,j] + Δy[i+1,j]) / (2·dx²)   (Crank–Nicolson, 0 ≤ i < n, 0 < j < n)
         y[0,j] = 0,   y[i,2] − 4·y[i,1] + 3·y[i,0] = 0,
         y[i,n−2] − 4·y[i,n−1] + 3·y[i,n] = 2·dx·(u[i] − y[i,n])   (1 ≤ i ≤ n),
         0 ≤ y ≤ 1,  −1 ≤ u ≤ 1,

with Δy[i,j] = y[i,j−1] − 2·y[i,j] + y[i,j+1], target ŷj = (1 − (j·dx)²)/2, dx = 1/n, dt = 1.58/n and
a = 0.001.
"""
from __future__ import annotations

import numpy as np

import modelgen as mg

HORIZON = 1.58
CONTROL_WEIGHT = 0.001


def build(n: int = 500) -> mg.Model:
    """The control problem on ``n`` time steps and ``n`` space intervals."""
    dx, dt = 1.0 / n, HORIZON / n
    target = 0.5 * (1 - (np.arange(n + 1) * dx) ** 2)
    weight = np.r_[1.0, np.full(n - 1, 2.0), 1.0]  # the trapezoidal rule's end points count half
    m = mg.Model("lqcp")
    y = m.var("y", (n + 1, n + 1), lb=0.0, ub=1.0)
    u = m.var("u", n + 1, lb=-1.0, ub=1.0)
    m.minimize(0.25 * dx * mg.sum(weight * (y[n] - target) ** 2)
               + 0.25 * CONTROL_WEIGHT * dt * mg.sum(weight[1:] * u[1:] ** 2))

    def laplacian(rows):
        return rows[:, :-2] - 2 * rows[:, 1:-1] + rows[:, 2:]

    m.subject_to("pde", (y[1:, 1:-1] - y[:-1, 1:-1]) / dt == 0.5 * (laplacian(y[:-1]) + laplacian(y[1:])) / dx ** 2)
    m.subject_to("ic", y[0] == 0)
    m.subject_to("bc1", y[1:, 2] - 4 * y[1:, 1] + 3 * y[1:, 0] == 0)
    m.subject_to("bc2", y[1:, n - 2] - 4 * y[1:, n - 1] + 3 * y[1:, n] == 2 * dx * (u[1:] - y[1:, n]))
    return m
