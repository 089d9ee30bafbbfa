"""One vehicle's collocation NLP: node variables, free duration, dynamics (7), path constraints (10).

Everything is in scaled units: a state ``q`` is stored as ``q / S_q`` (``S_q`` from its unit, the
scenario's reference length and time), times as ``t / T_ref``. The positions at the evaluation
points are linear maps of the node states (8): either substituted into every row that uses them,
or (``eval_states = "explicit"``) variables ``R`` of their own, tied to the nodes by linear
equalities, so that an avoidance row touches a handful of variables instead of every node of two
elements. Each vehicle has its own evaluation points ``eval_s`` (uniform unless refined).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

import modelgen as mg
from modelgen.model.expr import VarRef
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
    eval_s: np.ndarray
    R: Any = None

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def ne(self) -> int:
        """Number of evaluation points of this vehicle."""
        return len(self.eval_s)

    @property
    def position_names(self) -> tuple[str, ...]:
        return tuple(self.spec.model.position)

    def position(self, axes: tuple[str, ...], eval_idx: np.ndarray) -> list[Any]:
        """Scaled positions along ``axes`` at the evaluation points ``eval_idx`` (a 1-D index array)."""
        if self.R is not None:
            return [self.R[self.position_names.index(a), eval_idx] for a in axes]
        names = self.spec.model.state_names
        cols, weights = self.grid.state_local(self.eval_s[eval_idx])
        return [combine(cols, weights, self.X[names.index(a)]) for a in axes]

    def time(self, eval_idx: np.ndarray) -> Any:
        """Scaled time ``t_k = t0 + s_k T`` at evaluation points ``eval_idx``."""
        return self.t0 + self.eval_s[eval_idx] * self.T

    def position_terms(self, axis: str) -> tuple[np.ndarray, np.ndarray]:
        """Model-wide variable indices and weights whose products sum to ``axis`` at each evaluation point.

        ``(ne, w)`` arrays: one variable of ``R`` with weight 1 when the states are explicit, the
        ``nc`` node states of the element with their Lagrange weights when substituted. They let
        one family gather positions of many vehicles at once.
        """
        if self.R is not None:
            index = self.R.index[self.position_names.index(axis)][:, None]
            return index, np.ones(index.shape)
        cols, weights = self.grid.state_local(self.eval_s)
        return self.X.index[self.spec.model.state_names.index(axis)][cols], weights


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


def declare_vehicle(m: Any, index: int, spec: VehicleSpec, grid: Grid, scaling: Scaling, T: Any,
                    eval_s: np.ndarray, explicit: bool = False) -> VehicleNLP:
    """One vehicle's variables: node states ``X``, controls ``U`` and (``explicit``) evaluation-point positions ``R``."""
    xs, us = scaling.states(spec), scaling.controls(spec)
    xlb, xub = state_bounds(spec, grid, xs)
    ulb, uub = control_bounds(spec, grid, us)
    X = m.var(f"x_{spec.name}", shape=xlb.shape, lb=xlb, ub=xub)
    U = m.var(f"u_{spec.name}", shape=ulb.shape, lb=ulb, ub=uub)
    veh = VehicleNLP(index, spec, grid, scaling, X, U, T, spec.start_time / scaling.time, xs, us,
                     np.asarray(eval_s, dtype=float))
    if explicit:
        veh.R = m.var(f"r_{spec.name}", shape=(len(veh.position_names), veh.ne))
    return veh


@dataclass
class VehicleGroup:
    """Vehicles of one model with the same parameters: their constraints are one family per kind.

    Variables stay per vehicle; a family gathers them by model-wide index, with the vehicle as its
    first axis (or, at evaluation points, which differ in number per vehicle, one row per point).
    """

    label: str
    vehicles: list[VehicleNLP]
    durations: Any
    eval_bases: dict[str, tuple[list[np.ndarray], np.ndarray]] = field(default_factory=dict, repr=False)

    @property
    def first(self) -> VehicleNLP:
        return self.vehicles[0]

    def states(self, i: int) -> Any:
        """State ``i`` at every node of every vehicle, scaled: shape (vehicles, nodes)."""
        return VarRef(np.stack([v.X.index[i] for v in self.vehicles]), self.first.X.owner)

    def controls(self, j: int) -> Any:
        """Control ``j`` at every slot of every vehicle, scaled: shape (vehicles, slots)."""
        return VarRef(np.stack([v.U.index[j] for v in self.vehicles]), self.first.U.owner)

    def at_eval(self, i: int, kind: str) -> Any:
        """State (``kind="x"``) or control ``i`` at every evaluation point of every vehicle, scaled: one row per point."""
        columns, weights = self.eval_basis(kind)
        index = np.concatenate([(v.X if kind == "x" else v.U).index[i][c] for v, c in zip(self.vehicles, columns)])
        return mg.sum(weights * VarRef(index, self.first.X.owner), axis=-1)

    def eval_basis(self, kind: str) -> tuple[list[np.ndarray], np.ndarray]:
        """Per vehicle, the node (``"x"``) or slot (``"u"``) columns of its evaluation points, and all
        their Lagrange weights stacked; computed once per kind, since every state or control shares them."""
        if kind not in self.eval_bases:
            grid = self.first.grid
            local = [grid.state_local(v.eval_s) if kind == "x" else grid.control_local(v.eval_s) for v in self.vehicles]
            self.eval_bases[kind] = [c for c, _ in local], np.concatenate([w for _, w in local])
        return self.eval_bases[kind]


def group_vehicles(vehicles: list[VehicleNLP], T: Any) -> list[VehicleGroup]:
    """Vehicles grouped by model and parameters, in the order of their first member."""
    keys: dict[tuple, list[VehicleNLP]] = {}
    for v in vehicles:
        keys.setdefault((v.spec.model.name, tuple(sorted(v.spec.params.items()))), []).append(v)
    names = [key[0] for key in keys]
    groups = []
    for number, (key, members) in enumerate(keys.items()):
        label = key[0] if names.count(key[0]) == 1 else f"{key[0]}{number}"
        groups.append(VehicleGroup(label, members, VarRef(T.index[[v.index for v in members]][:, None], T.owner)))
    return groups


def add_vehicles(m: Any, specs: tuple[VehicleSpec, ...], grid: Grid, scaling: Scaling, T: Any,
                 eval_s: list[np.ndarray], explicit: bool = False,
                 fixed: frozenset[int] = frozenset()) -> tuple[list[VehicleNLP], dict[str, np.ndarray]]:
    """Declare every vehicle's variables, then the dynamics and path-constraint families of each group.

    ``explicit`` adds the positions at the evaluation points as variables (see the module). The
    vehicles in ``fixed`` get variables only (their trajectory is given, see
    :func:`modelgen.trajectory.problem.fix_vehicles`). Also returns the families with one row per
    evaluation point, each with the vehicle of every row.
    """
    vehicles = [declare_vehicle(m, a, spec, grid, scaling, T[a], eval_s[a], explicit) for a, spec in enumerate(specs)]
    point_rows: dict[str, np.ndarray] = {}
    for group in group_vehicles([v for v in vehicles if v.index not in fixed], T):
        add_dynamics(m, group)
        names = add_path_constraints(m, group) + (add_eval_positions(m, group) if explicit else [])
        owner = np.concatenate([np.full(v.ne, v.index) for v in group.vehicles])
        point_rows.update({name: owner for name in names})
    return vehicles, point_rows


def add_eval_positions(m: Any, group: VehicleGroup) -> list[str]:
    """``R = E·X``: the evaluation-point position variables tied to the node states, one row per point."""
    model = group.first.spec.model
    names = []
    for row, axis in enumerate(group.first.position_names):
        r = VarRef(np.concatenate([v.R.index[row] for v in group.vehicles]), m)
        names.append(m.subject_to(f"eval_{group.label}_{axis}",
                                  r - group.at_eval(model.state_names.index(axis), "x") == 0.0).name)
    return names


def add_dynamics(m: Any, group: VehicleGroup) -> None:
    """Collocation (7) at every (element, node) slot of every vehicle, one family per state.

    ``dx/dτ = (dt/dτ)·dx/dt`` with ``dt/dτ = (Δs_e/2)·T``: the factor is ``T/2`` per unit element.
    The paper prints ``2/t_f`` on the right-hand side of (7); that is a typo (see formulation.md).
    """
    first = group.first
    grid, spec = first.grid, first.spec
    slots = grid.colloc_nodes
    states = [group.states(i) for i in range(len(first.x_scale))]
    x_phys = [x[:, slots] * first.x_scale[i] for i, x in enumerate(states)]
    u_phys = [group.controls(j) * first.u_scale[j] for j in range(len(first.u_scale))]
    f = spec.model.dynamics(x_phys, u_phys, spec.params)
    cols, weights = grid.collocation_local()
    for i, name in enumerate(spec.model.state_names):
        factor = grid.half_widths * (first.scaling.time / first.x_scale[i])
        derivative = mg.sum(weights * states[i][:, cols], axis=-1)
        m.subject_to(f"dyn_{group.label}_{name}", derivative == factor * group.durations * f[i])


def add_path_constraints(m: Any, group: VehicleGroup) -> list[str]:
    """Path constraints ``g ≤ 0`` at the collocation nodes and at the evaluation points (10).

    State bounds hold at the nodes as variable bounds; they are repeated at the evaluation points
    as linear ranges, since the interpolating polynomial can overshoot between nodes. Returns the
    names of the families at the evaluation points.
    """
    first = group.first
    grid, spec = first.grid, first.spec
    nx, nu = len(first.x_scale), len(first.u_scale)
    slots = grid.colloc_nodes
    at_nodes = ([group.states(i)[:, slots] * first.x_scale[i] for i in range(nx)],
                [group.controls(j) * first.u_scale[j] for j in range(nu)])
    x_eval = [group.at_eval(i, "x") for i in range(nx)]
    at_eval = ([x * first.x_scale[i] for i, x in enumerate(x_eval)],
               [group.at_eval(j, "u") * first.u_scale[j] for j in range(nu)])
    at_points = []
    for where, (x, u) in (("nodes", at_nodes), ("eval", at_eval)):
        for name, g in spec.model.path(x, u, spec.params).items():
            family = m.subject_to(f"path_{group.label}_{name}_{where}", g <= 0.0)
            if where == "eval":
                at_points.append(family.name)
    limits = spec.model.bounds(spec.params)
    for i, name in enumerate(spec.model.state_names):
        lo, hi = limits.get(name, (-np.inf, np.inf))
        if np.isfinite(lo) or np.isfinite(hi):
            at_points.append(m.subject_to(f"bound_{group.label}_{name}_eval", x_eval[i], lb=lo / first.x_scale[i],
                                          ub=hi / first.x_scale[i]).name)
    return at_points
