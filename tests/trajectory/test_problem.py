"""The assembled NLP: sizes, the T/2 dynamics factor, pruning, duals and user-added vehicle models."""
from dataclasses import replace

import numpy as np
import pytest

import modelgen as mg
from modelgen.trajectory import avoidance, initial, problem
from modelgen.trajectory import scenario as sc
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.vehicles import Quantity, VehicleModel, register_model


def _two_vehicles(**sep):
    return sc.parse({
        "separation": {"distance": 10.0, **sep},
        "vehicles": [
            {"model": "planar", "start": {"x": 0, "y": 0, "vx": 10, "vy": 0}, "goal": {"x": 100, "y": 0}, "duration": [5, 30]},
            {"model": "planar", "start": {"x": 50, "y": -50, "vx": 0, "vy": 10}, "goal": {"x": 50, "y": 50}, "duration": [5, 30]},
        ],
        "scaling": {"length": 10.0},
    }, "test", "two")


def _with_states(s, eval_states):
    return replace(s, discretisation=replace(s.discretisation, eval_states=eval_states))


@pytest.mark.parametrize("eval_states", sc.EVAL_STATES)
def test_sizes_follow_the_formulation(eval_states):
    s = _with_states(sc.load("table1_double_integrator_case1"), eval_states)
    prob = problem.build(s)
    g = prob.grid
    na, nx, nu, ne = 2, 4, 2, g.ne
    pairs = (ne - 1) ** 2
    explicit = 2 * ne if eval_states == "explicit" else 0   # x, y at every evaluation point, and R = E·X
    n_vars = na * (nx * g.n_nodes + nu * g.n_colloc + explicit) + na + pairs * 3
    assert prob.model.n_vars == n_vars
    # dynamics, 2 path constraints at nodes and at eval points, vx/vy bounds at eval points,
    # per pair: disk polar rows + 4 corners per interval pair
    n_cons = na * (nx * g.n_colloc + 2 * (g.n_colloc + ne) + 2 * ne + explicit) + pairs * (1 + 4)
    assert prob.model.n_cons == n_cons
    assert prob.n_pair_intervals == pairs


def test_explicit_avoidance_rows_touch_only_their_own_states():
    """With explicit evaluation states, a corner row holds 2 positions per axis, 2 durations and its dual (dim + 1)."""
    from modelgen.nl.layout import layout

    widths = {}
    for eval_states in sc.EVAL_STATES:
        prob = problem.build(_with_states(sc.load("table1_case2"), eval_states))
        lay = layout(prob.model)
        family = prob.model.constraints["pairs_c11"]
        in_family = (lay.con_perm >= family.start) & (lay.con_perm < family.start + family.size)
        counts = np.diff(lay.jacobian.indptr)[in_family]
        widths[eval_states] = int(counts.max())
    assert widths["explicit"] == 2 * 2 + 2 + 3
    assert widths["substitute"] > 2 * widths["explicit"]


@pytest.mark.parametrize("name", ["table1_case1", "table1_case3", "fig3_obstacles"])
def test_explicit_and_substituted_states_give_the_same_constraint_values(name, tmp_path):
    """The same point, with R = E·X, gives every shared family the same values in both forms."""
    values = {}
    for eval_states in sc.EVAL_STATES:
        s = _with_states(sc.load(name), eval_states)
        prob = problem.build(s)
        problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in s.vehicles])
        x = np.concatenate([var.init.reshape(-1) for var in prob.model.variables.values()])
        from modelgen.model.evaluate import evaluate_body
        values[eval_states] = {n: evaluate_body(f.body, x) for n, f in prob.model.constraints.items()}
    shared = set(values["explicit"]) & set(values["substitute"])
    assert any(n.startswith("pairs_c") for n in shared) or name == "fig3_obstacles"
    for n in shared:
        np.testing.assert_allclose(values["explicit"][n], values["substitute"][n], atol=1e-9, err_msg=n)


def test_dynamics_use_half_the_duration(tmp_path):
    """An exact constant-acceleration trajectory satisfies every dynamics row of the written .nl.

    The rows hold ``D x = (Δs/2)·T·f``; with the paper's printed ``2/T`` they would not.
    """
    s = _two_vehicles()
    prob = problem.build(s)
    T = 12.0
    guesses = []
    for v in s.vehicles:
        t = prob.grid.node_s * T
        a = np.array([0.4, -0.3])
        p0 = np.array([v.start["x"], v.start["y"]])
        v0 = np.array([v.start["vx"], v.start["vy"]])
        X = np.vstack([p0[:, None] + v0[:, None] * t + 0.5 * a[:, None] * t**2, v0[:, None] + a[:, None] * t])
        U = np.repeat(a[:, None], prob.grid.n_colloc, axis=1)
        guesses.append(Trajectory(v.name, v.model, v.params, prob.grid, 0.0, T, X, U))
    problem.initialise(prob, guesses)
    for veh, g in zip(prob.vehicles, guesses):  # the goal was fixed elsewhere: keep the exact states
        veh.X.lb[:] = -np.inf
        veh.X.ub[:] = np.inf
        veh.X.init = g.X / veh.x_scale[:, None]
    nlmap = mg.write_nl(prob.model, tmp_path / "exact")
    read = mg.read_nl(nlmap.nl_path)
    x0 = read.x0
    body = mg.evaluate_constraints(read, x0)
    flat = np.empty(prob.model.n_cons)
    flat[nlmap.con_perm] = body
    for name, fam in prob.model.constraints.items():
        if name.startswith("dyn_"):
            np.testing.assert_allclose(flat[fam.start:fam.start + fam.size], 0.0, atol=1e-9, err_msg=name)


def test_pruning_drops_only_pairs_that_can_never_overlap():
    ne = 9
    wa = (0.0, 10.0, 12.0)
    wb = (6.0, 5.0, 6.0)
    s = np.linspace(0, 1, ne)
    windows = [np.array([w[i] for w in (wa, wb)]) for i in range(3)]
    full = avoidance.interval_pairs([s, s], *windows, prune=False)[:, 2:]
    kept = avoidance.interval_pairs([s, s], *windows, prune=True)[:, 2:]
    assert 0 < len(kept) < len(full)
    kept_set = {tuple(p) for p in kept}
    rng = np.random.default_rng(3)
    for k, j in full:
        if (k, j) in kept_set:
            continue
        for _ in range(50):  # any admissible durations: the time intervals stay apart
            Ta, Tb = rng.uniform(*wa[1:3]), rng.uniform(*wb[1:3])
            a_lo, a_hi = wa[0] + s[k] * Ta, wa[0] + s[k + 1] * Ta
            b_lo, b_hi = wb[0] + s[j] * Tb, wb[0] + s[j + 1] * Tb
            assert a_hi < b_lo or b_hi < a_lo


def test_initial_duals_lie_in_the_polar_set():
    s = sc.load("table1_case2")
    prob = problem.build(s)
    problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in s.vehicles])
    y = prob.pair_y
    assert np.all(prob.zone.cset.polar_value(y.init) <= 1 + 1e-9)
    assert np.all(np.any(y.init != 0, axis=1))


def test_pair_duals_start_with_a_time_component_within_one_over_d():
    """The time component starts no larger than the spatial part's bound 1/d (d scaled), and the
    grid still uses that range where the spatial part alone cannot separate."""
    s = sc.load("table1_double_integrator_case3")
    prob = problem.build(s)
    problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in s.vehicles])
    cap = s.length / s.separation.distance
    t = prob.pair_y.init[:, -1]
    assert np.max(np.abs(t)) <= cap + 1e-12
    assert np.max(np.abs(t)) == pytest.approx(cap)


def test_obstacle_duals_from_a_separated_guess_satisfy_the_constraints():
    s = sc.load("fig3_obstacles")
    prob = problem.build(s)
    problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in s.vehicles])
    for (a, o), (y, _) in prob.obstacle_duals.items():
        assert np.all(prob.obstacles[o].cset.polar_value(y.init) <= 1 + 1e-9)


def test_a_user_model_needs_no_other_change():
    def dynamics(x, u, p):
        return [u[0], u[1]]

    register_model(VehicleModel(
        name="test_single_integrator", description="velocity-controlled point",
        states=(Quantity("x", "m", (1, 0)), Quantity("y", "m", (1, 0))),
        controls=(Quantity("vx", "m/s", (1, -1)), Quantity("vy", "m/s", (1, -1))),
        position=("x", "y"), params={"vmax": 2.0}, dynamics=dynamics,
        bounds=lambda p: {"vx": (-p["vmax"], p["vmax"]), "vy": (-p["vmax"], p["vmax"])},
        from_path=lambda t, r, p: (r, np.gradient(r, t, axis=1)), speed=lambda p: p["vmax"],
    ))
    s = sc.parse({"vehicles": [{"model": "test_single_integrator", "start": {"x": 0, "y": 0},
                                "goal": {"x": 10, "y": 4}, "duration": [1, 50]}]}, "user", "user")
    prob = problem.build(s)
    problem.initialise(prob, [initial.straight_line(v, prob.grid) for v in s.vehicles])
    assert "dyn_test_single_integrator_x" in prob.model.constraints


def test_potential_field_guess_reaches_every_goal():
    s = sc.load("table1_case2")
    prob = problem.build(s)
    guesses = initial.potential_field(s, prob.grid)
    for g, v in zip(guesses, s.vehicles):
        np.testing.assert_allclose(g.X[:2, -1], [v.goal["x"], v.goal["y"]], atol=1e-9)
        assert v.duration[0] <= g.T <= v.duration[1]


@pytest.mark.parametrize("shape", ["disk", "box"])
def test_zone_shapes_build(shape):
    prob = problem.build(_two_vehicles(shape=shape))
    assert any(n.startswith("pairs_polar") for n in prob.model.constraints)


def test_separating_pair_duals_start_every_separated_row_feasible():
    """With ``separating``, every interval pair whose straight segments keep the separation (so a
    certificate exists) starts with its four corner values at least 1; the mean direction alone
    leaves some of them below, and rows in conflict are started no worse than by it."""
    from modelgen.scenarios import generators
    from modelgen.trajectory import certify, rounds

    s = generators.build("crossing", n=12, seed=3)
    prob = problem.build(s)
    guesses = [initial.straight_line(v, prob.grid) for v in s.vehicles]
    positions, times = rounds.scaled_points(prob, guesses)
    shape, distance = s.separation.shape, prob.zone_distance
    clearance = certify.segment_clearance(prob.pairs, positions, times, shape, distance)
    separated = np.isfinite(clearance) & (clearance >= 1 + 1e-6)
    values = {}
    for separating in (False, True):
        problem.initialise(prob, guesses, separating=separating)
        assert np.all(prob.zone.cset.polar_value(prob.pair_y.init) <= 1 + 1e-9)
        values[separating] = certify.corner_minimum(prob.pairs, positions, times, prob.pair_y.init)
    assert separated.sum() > 50 and np.any(values[False][separated] < 1)
    assert np.all(values[True][separated] >= 1)
    assert np.all(values[True] >= values[False] - 1e-12)
    assert np.any(values[True][clearance < 1] > values[False][clearance < 1])
