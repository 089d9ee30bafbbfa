"""One vehicle's collocation NLP: node variables, free duration, dynamics (7), path constraints (10).

Everything is in scaled units: a state ``q`` is stored as ``q / S_q`` (``S_q`` from its unit, the
scenario's reference length and time), times as ``t / T_ref``. The positions and times at the
evaluation points are linear maps of the variables (8), substituted, never new variables.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import modelgen as mg
from modelgen.trajectory.nodes import Grid
from modelgen.trajectory.scenario import VehicleSpec


@dataclass(frozen=True)
class Scaling:
    """Reference length and time: one scaled unit of each, in user units."""

    length: float
    time: float

    def states(self, spec: VehicleSpec) -> np.ndarray:
        return np.array([q.scale(self.length, self.time) for q in spec.model.states])

    def controls(self, spec: VehicleSpec) -> np.ndarray:
        return np.array([q.scale(self.length, self.time) for q in spec.model.controls])


@dataclass
class VehicleNLP:
    """The variables of one vehicle and the linear maps that give its evaluation-point values."""

    index: int
    spec: VehicleSpec
    grid: Grid
    scaling: Scaling
    X: Any
    U: Any
    T: Any
    t0: float
    x_scale: np.ndarray
    u_scale: np.ndarray

    @property
    def name(self) -> str:
        return self.spec.name

    def position(self, axes: tuple[str, ...], eval_idx: np.ndarray) -> list[Any]:
        """Scaled positions along ``axes`` at the evaluation points ``eval_idx`` (a 1-D index array)."""
        names = self.spec.model.state_names
        cols, weights = self.grid.state_local(self.grid.eval_s[eval_idx])
        return [combine(cols, weights, self.X[names.index(a)]) for a in axes]

    def time(self, eval_idx: np.ndarray) -> Any:
        """Scaled time ``t_k = t0 + s_k T`` at evaluation points ``eval_idx``."""
        return self.t0 + self.grid.eval_s[eval_idx] * self.T


def combine(cols: np.ndarray, weights: np.ndarray, vec: Any) -> Any:
    """``Σ_c weights[:, c] · vec[cols[:, c]]``: a sparse matrix–vector product as one family.

    Used instead of ``mg.dot`` with a dense interpolation matrix, whose structural zeros would
    otherwise become Jacobian entries.
    """
    return mg.sum(weights * vec[cols], axis=-1)


def state_bounds(spec: VehicleSpec, grid: Grid, x_scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scaled bounds on every node state; the start and goal states are fixed (boundary conditions (11)–(12))."""
    model = spec.model
    limits = model.bounds(spec.params)
    lo = np.array([limits.get(n, (-np.inf, np.inf))[0] for n in model.state_names]) / x_scale
    hi = np.array([limits.get(n, (-np.inf, np.inf))[1] for n in model.state_names]) / x_scale
    lb = np.repeat(lo[:, None], grid.n_nodes, axis=1)
    ub = np.repeat(hi[:, None], grid.n_nodes, axis=1)
    for column, given in ((0, spec.start), (-1, spec.goal)):
        for name, value in given.items():
            i = model.state_names.index(name)
            lb[i, column] = ub[i, column] = value / x_scale[i]
    return lb, ub


def control_bounds(spec: VehicleSpec, grid: Grid, u_scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scaled bounds on every control slot."""
    limits = spec.model.bounds(spec.params)
    names = spec.model.control_names
    lo = np.array([limits.get(n, (-np.inf, np.inf))[0] for n in names]) / u_scale
    hi = np.array([limits.get(n, (-np.inf, np.inf))[1] for n in names]) / u_scale
    return (np.repeat(lo[:, None], grid.n_colloc, axis=1), np.repeat(hi[:, None], grid.n_colloc, axis=1))


def add_vehicle(m: Any, index: int, spec: VehicleSpec, grid: Grid, scaling: Scaling,
                T: Any) -> VehicleNLP:
    """Declare one vehicle's node variables and its dynamics and path-constraint families."""
    xs, us = scaling.states(spec), scaling.controls(spec)
    xlb, xub = state_bounds(spec, grid, xs)
    ulb, uub = control_bounds(spec, grid, us)
    X = m.var(f"x_{spec.name}", shape=xlb.shape, lb=xlb, ub=xub)
    U = m.var(f"u_{spec.name}", shape=ulb.shape, lb=ulb, ub=uub)
    veh = VehicleNLP(index, spec, grid, scaling, X, U, T, spec.start_time / scaling.time, xs, us)
    add_dynamics(m, veh)
    add_path_constraints(m, veh)
    return veh


def add_dynamics(m: Any, veh: VehicleNLP) -> None:
    """Collocation (7) at every (element, node) slot, one family per state.

    ``dx/dτ = (dt/dτ)·dx/dt`` with ``dt/dτ = (Δs_e/2)·T``: the factor is ``T/2`` per unit element.
    The paper prints ``2/t_f`` on the right-hand side of (7); that is a typo (see formulation.md).
    """
    grid, spec = veh.grid, veh.spec
    slots = grid.colloc_nodes
    x_phys = [veh.X[i, slots] * veh.x_scale[i] for i in range(len(veh.x_scale))]
    u_phys = [veh.U[j] * veh.u_scale[j] for j in range(len(veh.u_scale))]
    f = spec.model.dynamics(x_phys, u_phys, spec.params)
    cols, weights = grid.collocation_local()
    for i, name in enumerate(spec.model.state_names):
        factor = grid.half_widths * (veh.scaling.time / veh.x_scale[i])
        m.subject_to(f"dyn_{spec.name}_{name}", combine(cols, weights, veh.X[i]) == factor * veh.T * f[i])


def add_path_constraints(m: Any, veh: VehicleNLP) -> None:
    """Path constraints ``g ≤ 0`` at the collocation nodes and at the evaluation points (10).

    State bounds hold at the nodes as variable bounds; they are repeated at the evaluation points
    as linear ranges, since the interpolating polynomial can overshoot between nodes.
    """
    grid, spec = veh.grid, veh.spec
    nx, nu = len(veh.x_scale), len(veh.u_scale)
    slots = grid.colloc_nodes
    at_nodes = ([veh.X[i, slots] * veh.x_scale[i] for i in range(nx)],
                [veh.U[j] * veh.u_scale[j] for j in range(nu)])
    xc, xw = grid.state_local(grid.eval_s)
    uc, uw = grid.control_local(grid.eval_s)
    at_eval = ([combine(xc, xw, veh.X[i]) * veh.x_scale[i] for i in range(nx)],
               [combine(uc, uw, veh.U[j]) * veh.u_scale[j] for j in range(nu)])
    for where, (x, u) in (("nodes", at_nodes), ("eval", at_eval)):
        for name, g in spec.model.path(x, u, spec.params).items():
            m.subject_to(f"path_{spec.name}_{name}_{where}", g <= 0.0)
    limits = spec.model.bounds(spec.params)
    for i, name in enumerate(spec.model.state_names):
        lo, hi = limits.get(name, (-np.inf, np.inf))
        if np.isfinite(lo) or np.isfinite(hi):
            m.subject_to(f"bound_{spec.name}_{name}_eval", combine(xc, xw, veh.X[i]),
                         lb=lo / veh.x_scale[i], ub=hi / veh.x_scale[i])
