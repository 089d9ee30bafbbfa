"""AC optimal power flow (``opf_662bus``, ``opf_6620bus``) of JuMP's benchmark set, on the IEEE
662- and 6620-bus data (``IEEE<n>.bus`` and ``IEEE<n>.branch``).

Each branch k from bus i to bus j carries, at bus j ("in") and at bus i ("out"), the flows

    p_in[k]  = V[j]·V[i]·(G_in[k]·cos(θ[j] − θ[i]) + B_in[k]·sin(θ[j] − θ[i])),
    p_out[k] = V[i]·V[j]·(G_out[k]·cos(θ[i] − θ[j]) + B_out[k]·sin(θ[i] − θ[j]))

(and q_in, q_out with sin and −cos), where the admittances G, B depend on the branch's tap ratio
and phase shift. A bus's power balance sums the flows of its own branches, and buses have
different numbers of branches: ``mg.sum(p_in, by=to, size=n_bus)`` is AMPL's
``sum {(k,i,j) in BRANCH: j = b} p_in[k]`` for every bus b. Load buses (type 0) balance exactly;
generator buses (types 2 and 3) keep their injections within limits, and the objective is the sum
of their squared active injections. The reference bus's angle, the shunts that are not dispatched,
the taps of fixed transformers and every phase shift but those of type-4 branches are fixed (the
shunts at the files' values, which lie outside the files' bounds [0, 0] at some buses: the bounds
hold for dispatched shunts only).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import modelgen as mg
from modelgen.errors import ModelError

VOLTAGE_MIN = np.array([0.85, 0.85, 0.92, 0.99])  # by bus type
VOLTAGE_MAX = np.array([1.15, 1.15, 1.08, 1.01])
TAP_MIN, TAP_MAX = 0.85, 1.15
P_GEN_UPPER = 1.10
DEGREES = 3.14159 / 180  # the original models' value of pi
BUS_COLUMNS, BRANCH_COLUMNS = 17, 13


@dataclass
class Network:
    """Buses and branches as arrays; powers in per unit (the files' MW / 100), angles in radians."""

    bus_type: np.ndarray
    p_gen: np.ndarray
    q_gen: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    p_load: np.ndarray
    q_load: np.ndarray
    g_shunt: np.ndarray
    b_shunt0: np.ndarray
    b_shunt_min: np.ndarray
    b_shunt_max: np.ndarray
    b_dispatch: np.ndarray
    frm: np.ndarray  # bus position of each branch's ends
    to: np.ndarray
    branch_type: np.ndarray
    g: np.ndarray  # conductance and susceptance of the series impedance r + i·x
    b: np.ndarray
    c: np.ndarray  # line charging
    def0: np.ndarray
    def_min: np.ndarray
    def_max: np.ndarray


def _table(path: Path, columns: range, dtype: type) -> np.ndarray:
    """Fields ``columns`` of every line of ``path``, as ``dtype`` (numbers parsed by numpy's reader)."""
    try:
        return np.loadtxt(path, dtype=dtype, usecols=columns, ndmin=2)
    except (ValueError, IndexError) as error:
        raise ModelError(f"{path}: {error}") from None


def read_network(bus_path: Path, branch_path: Path) -> Network:
    """The buses and branches of one system, branch ends matched to buses by their ids."""
    bus, branch = _table(bus_path, range(0, 2), str), _table(branch_path, range(1, 4), str)   # ids, types
    values, lines = _table(bus_path, range(3, BUS_COLUMNS), float), _table(branch_path, range(4, BRANCH_COLUMNS), float)
    ids = bus[:, 0]
    order = np.argsort(ids)
    ends = []
    for column in (0, 1):
        position = np.minimum(np.searchsorted(ids, branch[:, column], sorter=order), len(ids) - 1)
        found = order[position]
        unknown = np.flatnonzero(ids[found] != branch[:, column])
        if unknown.size:
            raise ModelError(f"{branch_path}: line {unknown[0] + 1}: no bus {branch[unknown[0], column]} in {bus_path}")
        ends.append(found)
    r, x = lines[:, 0], lines[:, 1]
    return Network(
        bus_type=bus[:, 1].astype(int), p_gen=values[:, 2] / 100, q_gen=values[:, 3] / 100,
        q_min=values[:, 4] / 100, q_max=values[:, 5] / 100, p_load=values[:, 6] / 100, q_load=values[:, 7] / 100,
        g_shunt=values[:, 8], b_shunt0=values[:, 9], b_shunt_min=values[:, 10], b_shunt_max=values[:, 11],
        b_dispatch=values[:, 12], frm=ends[0], to=ends[1], branch_type=branch[:, 2].astype(int),
        g=r / (r ** 2 + x ** 2), b=-x / (r ** 2 + x ** 2), c=lines[:, 2],
        def0=-lines[:, 6] * DEGREES, def_min=lines[:, 7] * DEGREES, def_max=lines[:, 8] * DEGREES,
    )


def build(data_dir: str | Path, buses: int = 662) -> mg.Model:
    """AC OPF on the IEEE ``buses``-bus system, read from ``data_dir``."""
    data_dir = Path(data_dir)
    net = read_network(data_dir / f"IEEE{buses}.bus", data_dir / f"IEEE{buses}.branch")
    n_bus, frm, to = len(net.bus_type), net.frm, net.to
    m = mg.Model(f"opf_{buses}")
    v = m.var("bus_voltage", n_bus, lb=VOLTAGE_MIN[net.bus_type], ub=VOLTAGE_MAX[net.bus_type], init=1)
    dispatched = net.b_dispatch != 0   # the others are fixed at their value, outside the files' bounds at some buses
    b_shunt = m.var("bus_b_shunt", n_bus, lb=np.where(dispatched, net.b_shunt_min, -np.inf),
                    ub=np.where(dispatched, net.b_shunt_max, np.inf), init=net.b_shunt0)
    angle = m.var("bus_angle", n_bus, init=0)
    tap = m.var("branch_tap", len(frm), lb=TAP_MIN, ub=TAP_MAX, init=1)
    shift = m.var("branch_def", len(frm), lb=net.def_min, ub=net.def_max, init=net.def0)
    angle.fix(mask=net.bus_type == 3)
    b_shunt.fix(mask=~dispatched)
    tap.fix(mask=(net.branch_type == 0) | (net.branch_type == 3))
    shift.fix(mask=net.branch_type != 4)

    g, b, c = net.g, net.b, net.c
    g_out = (-g * mg.cos(shift) + b * mg.sin(shift)) * tap
    g_in = (-g * mg.cos(shift) - b * mg.sin(shift)) * tap
    b_in = (g * mg.sin(shift) - b * mg.cos(shift)) * tap
    b_out = (-g * mg.sin(shift) - b * mg.cos(shift)) * tap
    g_self = net.g_shunt + mg.sum(g * tap ** 2, by=frm, size=n_bus) + np.bincount(to, g, n_bus)
    b_self = b_shunt + mg.sum(b * tap ** 2 + c / 2, by=frm, size=n_bus) + np.bincount(to, b + c / 2, n_bus)

    into, out = angle[to] - angle[frm], angle[frm] - angle[to]   # angle differences seen from each end
    p = (mg.sum(v[to] * v[frm] * (g_in * mg.cos(into) + b_in * mg.sin(into)), by=to, size=n_bus)
         + mg.sum(v[frm] * v[to] * (g_out * mg.cos(out) + b_out * mg.sin(out)), by=frm, size=n_bus)
         + v ** 2 * g_self)
    q = (mg.sum(v[to] * v[frm] * (g_in * mg.sin(into) - b_in * mg.cos(into)), by=to, size=n_bus)
         + mg.sum(v[frm] * v[to] * (g_out * mg.sin(out) - b_out * mg.cos(out)), by=frm, size=n_bus)
         - v ** 2 * b_self)

    load = net.bus_type == 0
    gen = (net.bus_type == 2) | (net.bus_type == 3)
    m.minimize(mg.sum((net.p_load[gen] + p[gen]) ** 2))
    m.subject_to("p_load_constr", net.p_gen[load] - net.p_load[load] - p[load] == 0)
    m.subject_to("q_load_constr", net.q_gen[load] - net.q_load[load] - q[load] == 0)
    m.subject_to("q_inj", net.q_load[gen] + q[gen], lb=net.q_min[gen], ub=net.q_max[gen])
    m.subject_to("p_inj", net.p_load[gen] + p[gen], lb=0, ub=P_GEN_UPPER * net.p_gen[gen])
    return m
