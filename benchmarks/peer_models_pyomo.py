"""JuMP's benchmark models in Pyomo, written as Pyomo's own ``examples/performance/jump/`` files
write them (sets, per-index rules, sums over generators), with the sizes as parameters.

The mathematics is the same as in ``modelgen/examples/`` (clnlbeam, lqcp, facility, opf), which
``benchmarks/peer_models.py`` runs beside these.
"""
from __future__ import annotations

from pathlib import Path

import pyomo.environ as pyo
from pyomo.environ import cos, sin

CLNLBEAM_ALPHA = 350


def clnlbeam(n: int) -> pyo.ConcreteModel:
    """The clamped elastic beam on ``n`` intervals."""
    model = pyo.ConcreteModel(name="clnlbeam")
    model.N = n
    model.h = 1.0 / n
    model.VarIdx = pyo.RangeSet(n + 1)
    model.t = pyo.Var(model.VarIdx, bounds=(-1.0, 1.0), initialize=lambda m, i: 0.05 * cos(i * m.h))
    model.x = pyo.Var(model.VarIdx, bounds=(-0.05, 0.05), initialize=lambda m, i: 0.05 * cos(i * m.h))
    model.u = pyo.Var(model.VarIdx, initialize=0.01)

    def c_rule(m):
        ex = 0
        for i in m.VarIdx:
            if i == m.N + 1:
                continue
            ex += 0.5 * m.h * (m.u[i + 1] ** 2 + m.u[i] ** 2) + 0.5 * CLNLBEAM_ALPHA * m.h * (cos(m.t[i + 1]) + cos(m.t[i]))
        return ex

    model.c = pyo.Objective(rule=c_rule)

    def cons1_rule(m, i):
        if i == m.N + 1:
            return pyo.Constraint.Skip
        return m.x[i + 1] - m.x[i] - (0.5 * m.h) * (sin(m.t[i + 1]) + sin(m.t[i])) == 0

    model.cons1 = pyo.Constraint(model.VarIdx, rule=cons1_rule)

    def cons2_rule(m, i):
        if i == m.N + 1:
            return pyo.Constraint.Skip
        return m.t[i + 1] - m.t[i] - (0.5 * m.h) * m.u[i + 1] - (0.5 * m.h) * m.u[i] == 0

    model.cons2 = pyo.Constraint(model.VarIdx, rule=cons2_rule)
    return model


def lqcp(n: int) -> pyo.ConcreteModel:
    """The boundary-controlled heat equation on ``n`` time steps and ``n`` space intervals."""
    model = pyo.ConcreteModel(name="lqcp")
    model.n = n
    model.m = n
    model.dx = 1.0 / model.n
    model.T = 1.58
    model.dt = model.T / model.n
    model.h2 = model.dx ** 2
    model.a = 0.001
    model.ns = pyo.RangeSet(0, model.n)
    model.ms = pyo.RangeSet(0, model.n)
    model.y = pyo.Var(model.ms, model.ns, bounds=(0.0, 1.0))
    model.u = pyo.Var(model.ms, bounds=(-1.0, 1.0))

    def yt(j, dx):
        return 0.5 * (1 - (j * dx) * (j * dx))

    def rule(model):
        return 0.25 * model.dx * (
            (model.y[model.m, 0] - yt(0, model.dx)) ** 2
            + 2 * sum((model.y[model.m, j] - yt(j, model.dx)) ** 2 for j in range(1, model.n))
            + (model.y[model.m, model.n] - yt(model.n, model.dx)) ** 2
        ) + 0.25 * model.a * model.dt * (2 * sum(model.u[i] ** 2 for i in range(1, model.m)) + model.u[model.m] ** 2)

    model.obj = pyo.Objective(rule=rule)

    def pde_rule(model, i, j):
        return (model.y[i + 1, j] - model.y[i, j]) / model.dt == 0.5 * (
            model.y[i, j - 1] - 2 * model.y[i, j] + model.y[i, j + 1]
            + model.y[i + 1, j - 1] - 2 * model.y[i + 1, j] + model.y[i + 1, j + 1]
        ) / model.h2

    model.pde = pyo.Constraint(pyo.RangeSet(0, model.n - 1), pyo.RangeSet(1, model.n - 1), rule=pde_rule)

    def ic_rule(model, j):
        return model.y[0, j] == 0

    model.ic = pyo.Constraint(model.ns, rule=ic_rule)

    def bc1_rule(model, i):
        return model.y[i, 2] - 4 * model.y[i, 1] + 3 * model.y[i, 0] == 0

    model.bc1 = pyo.Constraint(pyo.RangeSet(1, model.n), rule=bc1_rule)

    def bc2_rule(model, i):
        return (model.y[i, model.n - 2] - 4 * model.y[i, model.n - 1] + 3 * model.y[i, model.n]
                == (2 * model.dx) * (model.u[i] - model.y[i, model.n]))

    model.bc2 = pyo.Constraint(pyo.RangeSet(1, model.n), rule=bc2_rule)
    return model


def facility(g: int, f: int | None = None) -> pyo.ConcreteModel:
    """Facility location on a grid of ``g`` intervals per side with ``f`` facilities (default ``g``)."""
    model = pyo.ConcreteModel(name="facility")
    model.G = g
    model.F = g if f is None else f
    model.Grid = pyo.RangeSet(0, model.G)
    model.Facs = pyo.RangeSet(1, model.F)
    model.Dims = pyo.RangeSet(1, 2)
    model.d = pyo.Var()
    model.y = pyo.Var(model.Facs, model.Dims, bounds=(0.0, 1.0))
    model.z = pyo.Var(model.Grid, model.Grid, model.Facs, within=pyo.Binary)
    model.s = pyo.Var(model.Grid, model.Grid, model.Facs, bounds=(0.0, None))
    model.r = pyo.Var(model.Grid, model.Grid, model.Facs, model.Dims)

    def obj_rule(mod):
        return 1.0 * mod.d

    model.obj = pyo.Objective(rule=obj_rule)

    def assmt_rule(mod, i, j):
        return sum([mod.z[i, j, f] for f in mod.Facs]) == 1

    model.assmt = pyo.Constraint(model.Grid, model.Grid, rule=assmt_rule)
    big_m = 2 * 1.414

    def quadrhs_rule(mod, i, j, f):
        return mod.s[i, j, f] == mod.d + big_m * (1 - mod.z[i, j, f])

    model.quadrhs = pyo.Constraint(model.Grid, model.Grid, model.Facs, rule=quadrhs_rule)

    def quaddistk1_rule(mod, i, j, f):
        return mod.r[i, j, f, 1] == (1.0 * i) / mod.G - mod.y[f, 1]

    model.quaddistk1 = pyo.Constraint(model.Grid, model.Grid, model.Facs, rule=quaddistk1_rule)

    def quaddistk2_rule(mod, i, j, f):
        return mod.r[i, j, f, 2] == (1.0 * j) / mod.G - mod.y[f, 2]

    model.quaddistk2 = pyo.Constraint(model.Grid, model.Grid, model.Facs, rule=quaddistk2_rule)

    def quaddist_rule(mod, i, j, f):
        return mod.r[i, j, f, 1] ** 2 + mod.r[i, j, f, 2] ** 2 <= mod.s[i, j, f] ** 2

    model.quaddist = pyo.Constraint(model.Grid, model.Grid, model.Facs, rule=quaddist_rule)
    return model


class Bus:
    """One line of a ``.bus`` file, the loads and generation rescaled to per unit."""


class Branch:
    """One line of a ``.branch`` file, with its conductance and susceptance."""


def read_buses(path: Path) -> tuple[list[Bus], dict[str, int]]:
    """The buses of ``path`` and the position of each bus id."""
    bus, busmap = [], {}
    with open(path) as busfile:
        for i, line in enumerate(busfile):
            sp = line.split()
            b = Bus()
            busmap[sp[0]] = i
            b.bustype = int(sp[1])
            b.name = sp[2]
            b.voltage0 = float(sp[3])
            b.angle0 = float(sp[4])
            b.p_gen = float(sp[5]) / 100
            b.q_gen = float(sp[6]) / 100
            b.q_min = float(sp[7]) / 100
            b.q_max = float(sp[8]) / 100
            b.p_load = float(sp[9]) / 100
            b.q_load = float(sp[10]) / 100
            b.g_shunt = float(sp[11])
            b.b_shunt0 = float(sp[12])
            b.b_shunt_min = float(sp[13])
            b.b_shunt_max = float(sp[14])
            b.b_dispatch = float(sp[15])
            b.area = float(sp[16])
            bus.append(b)
    return bus, busmap


def read_branches(path: Path, busmap: dict[str, int]) -> list[Branch]:
    """The branches of ``path``, their ends as bus positions, angles in radians."""
    branch = []
    with open(path) as branchfile:
        for line in branchfile:
            sp = line.split()
            b = Branch()
            b.frm = busmap[sp[1]]
            b.to = busmap[sp[2]]
            b.branchtype = int(sp[3])
            b.r = float(sp[4])
            b.x = float(sp[5])
            b.c = float(sp[6])
            b.tap0 = float(sp[7])
            b.tap_min0 = float(sp[8])
            b.tap_max0 = float(sp[9])
            b.def0 = float(sp[10]) * -3.14159 / 180
            b.def_min = float(sp[11]) * 3.14159 / 180
            b.def_max = float(sp[12]) * 3.14159 / 180
            b.g = b.r / (b.r ** 2 + b.x ** 2)
            b.b = -b.x / (b.r ** 2 + b.x ** 2)
            branch.append(b)
    return branch


BUS_VOLTAGE_MIN = {0: 0.85, 1: 0.85, 2: 0.92, 3: 0.99}
BUS_VOLTAGE_MAX = {0: 1.15, 1: 1.15, 2: 1.08, 3: 1.01}
BRANCH_TAP_MIN, BRANCH_TAP_MAX = 0.85, 1.15
P_GEN_UPPER = 1.10


def opf(data_dir: Path, buses: int) -> pyo.ConcreteModel:
    """AC optimal power flow on the IEEE ``buses``-bus system read from ``data_dir``."""
    bus, busmap = read_buses(Path(data_dir) / f"IEEE{buses}.bus")
    branch = read_branches(Path(data_dir) / f"IEEE{buses}.branch", busmap)
    nbus, nbranch = len(bus), len(branch)
    in_lines = [[] for _ in range(nbus)]
    out_lines = [[] for _ in range(nbus)]
    for i in range(nbranch):
        out_lines[branch[i].frm].append(i)
        in_lines[branch[i].to].append(i)

    model = pyo.ConcreteModel(name="opf")
    model.bus_voltage = pyo.Var(range(nbus), bounds=lambda model, i: (BUS_VOLTAGE_MIN[bus[i].bustype],
                                                                      BUS_VOLTAGE_MAX[bus[i].bustype]), initialize=1)
    # a shunt that is not dispatched is fixed at its value, which the files put outside their bounds
    # [0, 0] at 131 of 662 buses, and Pyomo refuses to write a fixed value outside its bounds
    model.bus_b_shunt = pyo.Var(range(nbus), bounds=lambda model, i: (bus[i].b_shunt_min, bus[i].b_shunt_max)
                                if bus[i].b_dispatch != 0 else (None, None), initialize=lambda model, i: bus[i].b_shunt0)
    model.bus_angle = pyo.Var(range(nbus), initialize=0)
    model.branch_tap = pyo.Var(range(nbranch), bounds=(BRANCH_TAP_MIN, BRANCH_TAP_MAX), initialize=1)
    model.branch_def = pyo.Var(range(nbranch), bounds=lambda model, i: (branch[i].def_min, branch[i].def_max),
                               initialize=lambda model, i: branch[i].def0)

    def Gself(k):
        return (bus[k].g_shunt + sum(branch[i].g * model.branch_tap[i] ** 2 for i in out_lines[k])
                + sum(branch[i].g for i in in_lines[k]))

    def Gout(i):
        return (-branch[i].g * cos(model.branch_def[i]) + branch[i].b * sin(model.branch_def[i])) * model.branch_tap[i]

    def Gin(i):
        return (-branch[i].g * cos(model.branch_def[i]) - branch[i].b * sin(model.branch_def[i])) * model.branch_tap[i]

    def Bself(k):
        return (model.bus_b_shunt[k] + sum(branch[i].b * model.branch_tap[i] ** 2 + branch[i].c / 2 for i in out_lines[k])
                + sum(branch[i].b + branch[i].c / 2 for i in in_lines[k]))

    def Bin(i):
        return (branch[i].g * sin(model.branch_def[i]) - branch[i].b * cos(model.branch_def[i])) * model.branch_tap[i]

    def Bout(i):
        return (-branch[i].g * sin(model.branch_def[i]) - branch[i].b * cos(model.branch_def[i])) * model.branch_tap[i]

    v, angle = model.bus_voltage, model.bus_angle

    def p_in(k):
        return sum(v[k] * v[branch[i].frm] * (Gin(i) * cos(angle[k] - angle[branch[i].frm])
                                              + Bin(i) * sin(angle[k] - angle[branch[i].frm])) for i in in_lines[k])

    def p_out(k):
        return sum(v[k] * v[branch[i].to] * (Gout(i) * cos(angle[k] - angle[branch[i].to])
                                             + Bout(i) * sin(angle[k] - angle[branch[i].to])) for i in out_lines[k])

    def q_in(k):
        return sum(v[k] * v[branch[i].frm] * (Gin(i) * sin(angle[k] - angle[branch[i].frm])
                                              - Bin(i) * cos(angle[k] - angle[branch[i].frm])) for i in in_lines[k])

    def q_out(k):
        return sum(v[k] * v[branch[i].to] * (Gout(i) * sin(angle[k] - angle[branch[i].to])
                                             - Bout(i) * cos(angle[k] - angle[branch[i].to])) for i in out_lines[k])

    model.obj = pyo.Objective(expr=sum((bus[k].p_load + p_in(k) + p_out(k) + v[k] ** 2 * Gself(k)) ** 2
                                       for k in range(nbus) if bus[k].bustype == 2 or bus[k].bustype == 3))

    def p_load_rule(model, k):
        if bus[k].bustype != 0:
            return pyo.Constraint.Skip
        return bus[k].p_gen - bus[k].p_load - p_in(k) - p_out(k) - v[k] ** 2 * Gself(k) == 0

    model.p_load_constr = pyo.Constraint(range(nbus), rule=p_load_rule)

    def q_load_rule(model, k):
        if bus[k].bustype != 0:
            return pyo.Constraint.Skip
        return bus[k].q_gen - bus[k].q_load - q_in(k) - q_out(k) + v[k] ** 2 * Bself(k) == 0

    model.q_load_constr = pyo.Constraint(range(nbus), rule=q_load_rule)

    def q_inj_rule(model, k):
        if not (bus[k].bustype == 2 or bus[k].bustype == 3):
            return pyo.Constraint.Skip
        return (bus[k].q_min, bus[k].q_load + q_in(k) + q_out(k) - v[k] ** 2 * Bself(k), bus[k].q_max)

    model.q_inj_rule = pyo.Constraint(range(nbus), rule=q_inj_rule)

    def p_inj_rule(model, k):
        if not (bus[k].bustype == 2 or bus[k].bustype == 3):
            return pyo.Constraint.Skip
        return (0, bus[k].p_load + p_in(k) + p_out(k) + v[k] ** 2 * Gself(k), P_GEN_UPPER * bus[k].p_gen)

    model.p_inj_rule = pyo.Constraint(range(nbus), rule=p_inj_rule)

    for i in range(nbus):
        if bus[i].bustype == 3:
            model.bus_angle[i].fixed = True
        if bus[i].b_dispatch == 0:
            model.bus_b_shunt[i].fixed = True
    for i in range(nbranch):
        if branch[i].branchtype == 3 or branch[i].branchtype == 0:
            model.branch_tap[i].fixed = True
        if branch[i].branchtype != 4:
            model.branch_def[i].fixed = True
    return model
