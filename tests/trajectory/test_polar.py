"""Polar sets: the NLP's rows define C°, and separation by a dual matches geometric membership."""
import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from modelgen.trajectory.polar import Ball, Polytope, SpaceTimeSet, box

SETS = {
    "box2": SpaceTimeSet(box([1.0, 0.5]), "none"),
    "box2_window": SpaceTimeSet(box([1.0, 0.5]), "window", 0.8),
    "box3_window": SpaceTimeSet(box([1.0, 0.5, 2.0]), "window", 1.5),
    "hexagon": SpaceTimeSet(Polytope(np.array([[1, 0], [0.5, 0.9], [-0.5, 0.9], [-1, 0],
                                               [-0.5, -0.9], [0.6, -0.8]], float)), "window", 0.7),
    "disk": SpaceTimeSet(Ball(1.3, 2), "none"),
    "disk_window": SpaceTimeSet(Ball(1.3, 2), "window", 0.6),
    "ball3": SpaceTimeSet(Ball(0.9, 3), "none"),
}


def rows_value(cset, y, aux):
    return np.concatenate([np.atleast_1d(g).ravel() for _, g in cset.polar_rows(y[None, :], aux[None, :])])


def max_separation(cset, z):
    """max yᵀz over the rows of polar_rows (an independent optimiser, not best_dual)."""
    d, na = cset.dual_dim, cset.n_aux
    if na == 0 and isinstance(cset.space, Polytope):
        a = cset.polar_rows(np.eye(d))[0][1].T + 1.0  # rows: a y <= 1
        res = linprog(-z, A_ub=a, b_ub=np.ones(len(a)), bounds=[(None, None)] * d)
        return -res.fun
    best = -np.inf
    for start in np.random.default_rng(0).normal(size=(4, d + na)) * 0.1:
        res = minimize(lambda v: -v[:d] @ z, start, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": lambda v: -rows_value(cset, v[:d], v[d:])}])
        if res.success:
            best = max(best, -res.fun)
    return best


@pytest.mark.parametrize("name", sorted(SETS))
def test_polar_membership_matches_brute_check(name):
    cset = SETS[name]
    rng = np.random.default_rng(len(name))
    z = rng.uniform(-2.5, 2.5, size=(60, cset.dual_dim))
    inside = cset.contains(z)
    gauge_like = np.maximum(cset.space.gauge(z[:, : cset.space.dim]),
                            np.abs(z[:, -1]) / cset.half_window if cset.time_mode == "window" else 0)
    for zi, ins, g in zip(z, inside, gauge_like):
        if abs(g - 1) < 0.02:
            continue  # too close to the boundary to decide numerically
        best = max_separation(cset, zi)
        if ins:
            assert best < 1.0, (zi, best)  # no y in C° separates a point inside C
        else:
            assert best >= 1.0 - 1e-6, (zi, best)
            y = cset.best_dual(zi[None, :])[0]
            assert y @ zi >= 1.0 - 1e-9  # and the analytic dual finds one
            assert cset.polar_value(y[None, :])[0] <= 1.0 + 1e-9


@pytest.mark.parametrize("name", ["box2_window", "disk_window", "hexagon"])
def test_rows_agree_with_support_function(name):
    cset = SETS[name]
    rng = np.random.default_rng(1)
    y = rng.normal(size=(200, cset.dual_dim))
    aux = np.abs(y[:, -1:]) if cset.n_aux else None
    rows = np.column_stack([g if g.ndim > 1 else g[:, None]
                            for _, g in cset.polar_rows(y, aux)])
    member = np.all(rows <= 1e-12, axis=1)
    np.testing.assert_array_equal(member, cset.polar_value(y) <= 1.0 + 1e-12)


def test_theorem_four_corners_exclude_conflict():
    """Random segment pairs in (x, y, t): a dual meeting (22),(32)–(34) leaves no conflict between them."""
    zone = SpaceTimeSet(box([1.0, 1.0]), "free")
    a_rows = zone.polar_rows(np.eye(3))[0][1].T + 1.0  # a y <= 1
    rng = np.random.default_rng(7)
    alpha = np.linspace(0, 1, 201)
    checked = 0
    for _ in range(300):
        v = rng.uniform(-3, 3, size=(2, 3))
        w = rng.uniform(-3, 3, size=(2, 3))
        corners = np.array([vi - wj for vi in v for wj in w])
        # find y in C° with y·corner >= 1 for all four (LP feasibility)
        res = linprog(np.zeros(3), A_ub=np.vstack([a_rows, -corners]),
                      b_ub=np.concatenate([np.ones(len(a_rows)), -np.ones(4)]),
                      bounds=[(None, None)] * 3)
        if res.status != 0:
            continue
        checked += 1
        v3 = alpha[:, None] * v[0] + (1 - alpha[:, None]) * v[1]
        w3 = alpha[:, None] * w[0] + (1 - alpha[:, None]) * w[1]
        diff = v3[:, None, :] - w3[None, :, :]
        assert np.all(diff @ res.x >= 1 - 1e-7)
        same_time = np.abs(diff[..., 2]) < 1e-2
        assert not np.any(same_time & (np.max(np.abs(diff[..., :2]), axis=-1) < 1 - 1e-2))
    assert checked > 50
