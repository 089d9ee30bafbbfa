"""The solver-independent checks on trajectories with known answers."""
import numpy as np

from modelgen.trajectory import checks
from modelgen.trajectory.nodes import make_grid
from modelgen.trajectory.scenario import ObstacleSpec, SeparationSpec
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.vehicles import PLANAR, POINT_MASS_3D

GRID = make_grid(2, 5, 7)


def _uniform(name, start, velocity, T, t0=0.0, accel=(0.0, 0.0)):
    """Exact double-integrator trajectory with constant acceleration (a polynomial of degree 2)."""
    t = GRID.node_s * T
    a = np.array(accel)
    pos = np.array(start)[:, None] + np.array(velocity)[:, None] * t + 0.5 * a[:, None] * t**2
    vel = np.array(velocity)[:, None] + a[:, None] * t
    U = np.repeat(a[:, None], GRID.n_colloc, axis=1)
    return Trajectory(name, PLANAR, PLANAR.params, GRID, t0, T, np.vstack([pos, vel]), U)


def test_separation_of_two_crossing_lines():
    # a moves along y=0, b along x=5 offset 3 s later; they are never closer than the analytic minimum
    a = _uniform("a", (0.0, 0.0), (1.0, 0.0), 10.0)
    b = _uniform("b", (5.0, -5.0), (0.0, 1.0), 10.0)
    sep = SeparationSpec("disk", 2.0, ("x", "y"), False, 0.0)
    out = checks.separation([a, b], sep)
    # r_a - r_b = (t - 5, 5 - t): distance sqrt(2)|t - 5|, zero at t = 5
    assert out["min_ratio"] < 1e-3 and out["min_ratio_poly"] < 1e-3
    b_late = _uniform("b", (5.0, -5.0), (0.0, 1.0), 10.0, t0=3.0)
    out = checks.separation([a, b_late], sep)
    # r_a(t) - r_b(t) = (t - 5, 5 - (t - 3)) -> min over t of |.| = sqrt(2)*1.5 (at t = 6.5)
    np.testing.assert_allclose(out["min_ratio"], np.sqrt(2) * 1.5 / 2.0, rtol=1e-4)
    np.testing.assert_allclose(out["pairs"]["a-b"]["time_of_min"], 6.5, atol=1e-2)


def test_separation_only_counts_times_both_exist():
    a = _uniform("a", (0.0, 0.0), (1.0, 0.0), 5.0)
    b = _uniform("b", (0.0, 0.0), (1.0, 0.0), 5.0, t0=6.0)  # same path, after a has finished
    out = checks.separation([a, b], SeparationSpec("disk", 1.0, ("x", "y"), False, 0.0))
    assert out["min_ratio"] == float("inf")


def test_obstacle_incursion_respects_time_window():
    tr = _uniform("a", (-10.0, 0.0), (1.0, 0.0), 20.0)  # passes x = 0 at t = 10
    box = ObstacleSpec("b", "box", ("x", "y"), np.array([0.0, 0.0]), np.array([2.0, 2.0]), None, np.zeros(2))
    out = checks.obstacle_incursion([tr], (box,))
    np.testing.assert_allclose(out["max_incursion"], 1.0, atol=1e-3)  # reaches the centre
    early = ObstacleSpec("b", "box", ("x", "y"), np.array([0.0, 0.0]), np.array([2.0, 2.0]), (0.0, 7.9), np.zeros(2))
    assert checks.obstacle_incursion([tr], (early,))["max_incursion"] == 0.0
    moving = ObstacleSpec("m", "disk", ("x", "y"), np.array([-10.0, 5.0]), np.array([1.0]), None, np.array([1.0, 0.0]))
    assert checks.obstacle_incursion([tr], (moving,))["max_incursion"] == 0.0  # rides 5 m beside it


def test_reintegration_of_an_exact_trajectory_is_tiny():
    tr = _uniform("a", (0.0, 0.0), (3.0, 1.0), 8.0, accel=(0.5, -0.25))
    out = checks.reintegrate(tr)
    assert out["max_relative_error"] < 1e-8


def test_reintegration_detects_inconsistent_dynamics():
    tr = _uniform("a", (0.0, 0.0), (3.0, 1.0), 8.0, accel=(0.5, -0.25))
    tr.U = tr.U * 0.0  # controls no longer produce these states
    assert checks.reintegrate(tr)["max_relative_error"] > 0.1


def test_point_mass_level_flight_is_an_equilibrium():
    """Thrust = drag, n = 1, no bank: the 3-D model flies straight and level at constant speed."""
    p = POINT_MASS_3D.params
    V = 200.0
    drag = 0.5 * p["rho"] * p["S"] * V**2 * p["CD0"] + p["K"] * (p["mass"] * p["g"]) ** 2 / (0.5 * p["rho"] * p["S"] * V**2)
    f = POINT_MASS_3D.dynamics(np.array([0, 0, 1e4, V, 0.0, 0.3]), np.array([drag, 1.0, 0.0]), p)
    np.testing.assert_allclose(f, [V * np.cos(0.3), V * np.sin(0.3), 0, 0, 0, 0], atol=1e-9)


SEPARATION = SeparationSpec("disk", 1.0, ("x", "y"), False, 0.0)
SPEED = 2.0


def _from_curve(name, curve, T, t0=0.0, grid=GRID, eval_s=None):
    """A trajectory whose node positions are ``curve(s)`` (2 × len(s)); the checks read positions only."""
    pos = curve(grid.node_s)
    X = np.vstack([pos, np.zeros_like(pos)])
    return Trajectory(name, PLANAR, PLANAR.params, grid, t0, T, X, np.zeros((2, grid.n_colloc)),
                      None if eval_s is None else np.asarray(eval_s, float))


def _bump(s):
    """Zero at the evaluation points 0, 1/6, 1/3, 1/2 of GRID's first element, 0.2 high at s = 1/4, zero after."""
    first = s * (s - 1 / 6) * (s - 1 / 3) * (s - 1 / 2)
    return np.where(s <= 0.5, first * 0.2 / (0.25 * (1 / 12) ** 2 * 0.25), 0.0)


def bumped_pair():
    """``a`` (12 s) bulges 0.2 towards ``b`` (30 s) at t = 3 s, between evaluation points; both move
    along x at the same speed 1.05 apart, so the straight segments keep a ratio of 1.05 and the
    polynomials dip to 0.85. t = 3 s is in a's interval 1 and in b's interval 0."""
    a = _from_curve("a", lambda s: np.vstack([SPEED * 12.0 * s, _bump(s)]), 12.0)
    b = _from_curve("b", lambda s: np.vstack([SPEED * 30.0 * s, np.full_like(s, 1.05)]), 30.0)
    return a, b


def _random_vehicles():
    """Wiggly trajectories with different start times, durations, grids and (non-uniform) evaluation points."""
    rng = np.random.default_rng(3)
    other_grid = make_grid(3, 6, 5, "lgl")
    trajs = []
    for k, (t0, T, grid, eval_s) in enumerate([
        (0.0, 10.0, GRID, None),
        (1.5, 8.0, GRID, [0.0, 0.01, 0.2, 0.5, 0.52, 1.0]),
        (3.0, 12.0, other_grid, None),
        (-2.0, 9.0, other_grid, [0.0, 0.3, 0.31, 0.9, 1.0]),
        (30.0, 5.0, GRID, None),  # never meets the others
    ]):
        start, goal = rng.uniform(-4, 4, 2), rng.uniform(-4, 4, 2)
        noise = rng.normal(0.0, 0.7, (2, grid.n_nodes))
        trajs.append(_from_curve(f"v{k}", lambda s: start[:, None] + (goal - start)[:, None] * s + noise,
                                 T, t0, grid, eval_s))
    return trajs


def _reference_separation(trajs, spec, fine=200001):
    """Per pair, in a plain loop with the trajectories' own interpolants: the minimum ratio over the
    union of the two vehicles' dense times, and over a very fine uniform grid of their common window."""
    shape = checks.zone_shape(spec)
    out = {}
    for i, a in enumerate(trajs):
        for b in trajs[i + 1:]:
            t = np.union1d(checks.vehicle_times(a), checks.vehicle_times(b))
            t = t[a.exists(t) & b.exists(t)]
            entry = {}
            for kind in checks.INTERPOLANTS:
                if len(t) == 0:
                    entry[kind] = entry[kind + "_fine"] = float("inf")
                    continue
                uniform = np.linspace(t[0], t[-1], fine)
                entry[kind] = _ratio(a, b, t, spec, kind, shape).min()
                entry[kind + "_fine"] = _ratio(a, b, uniform, spec, kind, shape).min()
            out[f"{a.name}-{b.name}"] = entry
    return out


def _ratio(a, b, t, spec, kind, shape):
    positions = (a.segment_positions, b.segment_positions) if kind == "segment" else (a.poly_positions, b.poly_positions)
    return shape.gauge((positions[0](t, spec.axes) - positions[1](t, spec.axes)).T)


def test_vehicle_times_put_enough_points_inside_every_interval():
    eval_s = np.array([0.0, 0.002, 0.1, 0.55, 0.5501, 1.0])
    tr = _from_curve("a", lambda s: np.vstack([s, s]), 37.0, t0=4.0, eval_s=eval_s)
    t = checks.vehicle_times(tr)
    assert np.all(np.diff(t) > 0)
    assert np.isin(tr.eval_times, t).all()
    inside = [np.sum((t > lo) & (t < hi)) for lo, hi in zip(tr.eval_times[:-1], tr.eval_times[1:])]
    assert min(inside) >= 50
    assert [np.sum((t > lo) & (t < hi)) for lo, hi in zip(tr.eval_times[:-1], tr.eval_times[1:])] == inside
    assert len(checks.vehicle_times(tr, points_per_interval=7)) == len(eval_s) + 7 * (len(eval_s) - 1)


def test_dense_samples_of_every_pair_cover_every_interval_of_both():
    trajs = _random_vehicles()
    for i, a in enumerate(trajs):
        for b in trajs[i + 1:]:
            t = np.union1d(checks.vehicle_times(a), checks.vehicle_times(b))
            for tr in (a, b):
                counts = [np.sum((t > lo) & (t < hi)) for lo, hi in zip(tr.eval_times[:-1], tr.eval_times[1:])]
                assert min(counts) >= 50


def test_prepared_interpolants_match_the_trajectory_interpolants():
    t = np.linspace(-3.0, 40.0, 3001)  # also outside the horizons, where both clamp
    for tr in _random_vehicles():
        np.testing.assert_allclose(checks.Interpolant(tr, ("x", "y"))(t), tr.poly_positions(t, ("x", "y")),
                                   rtol=0, atol=1e-11)


def test_fleet_gives_each_vehicles_own_numbers_across_grids():
    trajs = _random_vehicles()   # two grids: 2 elements of 5 CGL nodes, 3 of 6 LGL nodes
    curves = [checks.Interpolant(tr, ("x", "y")) for tr in trajs]
    rng = np.random.default_rng(5)
    vehicles = rng.integers(0, len(trajs), 4000)
    t = rng.uniform(-3.0, 40.0, 4000)   # also outside the horizons, where both clamp
    t[:len(trajs) * 4] = np.concatenate([[tr.t0, tr.tf, tr.t0 + tr.T * b, tr.t0 + tr.T * 0.5]
                                         for tr, b in zip(trajs, (0.5, 1 / 3, 2 / 3, 0.5, 0.5))])   # element bounds
    vehicles[:len(trajs) * 4] = np.repeat(np.arange(len(trajs)), 4)
    got = checks.Fleet(curves).at(vehicles, t)
    for v, curve in enumerate(curves):
        np.testing.assert_array_equal(got[:, vehicles == v], curve(t[vehicles == v]))


def test_separation_agrees_with_a_per_pair_reference(monkeypatch):
    trajs = _random_vehicles()
    for spec in (SEPARATION, SeparationSpec("box", 1.5, ("x", "y"), False, 0.0)):
        shape = checks.zone_shape(spec)
        reference = _reference_separation(trajs, spec)
        blocked = []
        for budget in (checks.SAMPLE_BUDGET, 1):  # one block of owners, and one owner per block
            monkeypatch.setattr(checks, "SAMPLE_BUDGET", budget)
            blocked.append(checks.separation(trajs, spec))
        assert blocked[0] == blocked[1]
        out = blocked[0]
        assert out["pairs"].keys() == reference.keys()
        for name, expected in reference.items():
            got = out["pairs"][name]
            a, b = (trajs[int(v[1:])] for v in name.split("-"))
            for kind, key in (("segment", "time_of_min"), ("poly", "time_of_min_poly")):
                if expected[kind] == float("inf"):
                    assert got[kind] == float("inf") and got[key] is None
                    continue
                # the reported minimum is the ratio at the reported time, no worse than the dense
                # samples, and as low as a 200001-point grid finds it
                np.testing.assert_allclose(_ratio(a, b, np.array([got[key]]), spec, kind, shape), got[kind], rtol=1e-10)
                assert got[kind] <= expected[kind] + 1e-12
                assert expected[kind + "_fine"] - 1e-4 <= got[kind] <= expected[kind + "_fine"] + 1e-3
        np.testing.assert_allclose(out["min_ratio"], min(e["segment"] for e in out["pairs"].values()))
        np.testing.assert_allclose(out["min_ratio_poly"], min(e["poly"] for e in out["pairs"].values()))
    assert out["pairs"]["v0-v4"]["poly"] == float("inf") and out["pairs"]["v0-v4"]["time_of_min_poly"] is None


def test_piece_boxes_bound_every_pair_from_below_and_hold_their_pieces():
    trajs = _random_vehicles()
    for spec in (SEPARATION, SeparationSpec("box", 1.5, ("x", "y"), False, 0.0)):
        out = checks.separation(trajs, spec)
        first, second = np.triu_indices(len(trajs), 1)
        curves = [checks.Interpolant(tr, spec.axes) for tr in trajs]
        bound = checks._lower_bounds(curves, checks.zone_shape(spec), first, second, np.inf)
        sampled = np.array([out["pairs"][f"{trajs[a].name}-{trajs[b].name}"]["poly"] for a, b in zip(first, second)])
        assert np.all(bound <= sampled + 1e-12)
        assert np.any(np.isfinite(bound) & (bound > 0))  # not trivially zero: far pairs are told apart
        for tr in trajs:
            curve = checks.Interpolant(tr, spec.axes)
            windows, lows, highs = curve.piece_bounds
            for (start, end), low, high in zip(windows, lows.T, highs.T):
                values = curve(np.linspace(start, end, 501))
                assert np.all(values >= low[:, None] - 1e-12) and np.all(values <= high[:, None] + 1e-12)


def test_violations_skip_only_pairs_that_cannot_fall_below_the_threshold(monkeypatch):
    far = _from_curve("far", lambda s: np.vstack([8.0 + 2.0 * s, np.full_like(s, 8.0)]), 10.0)   # flies beside the rest
    trajs = _random_vehicles() + [far]
    lowest = checks.separation(trajs, SEPARATION)["min_ratio_poly"]
    first, second = np.triu_indices(len(trajs), 1)
    curves = [checks.Interpolant(tr, SEPARATION.axes) for tr in trajs]
    bound = checks._lower_bounds(curves, checks.zone_shape(SEPARATION), first, second, np.inf)
    assert np.any(np.isfinite(bound) & (bound >= 0.99))  # a pair that meets the others is skipped
    for threshold in (lowest + 1e-9, 0.99, 1.5, 3.0):
        pruned = checks.polynomial_violations(trajs, SEPARATION, threshold=threshold)
        with monkeypatch.context() as patch:
            patch.setattr(checks, "_lower_bounds", lambda curves, shape, first, second, *_: np.zeros(len(first)))
            assert checks.polynomial_violations(trajs, SEPARATION, threshold=threshold) == pruned


def test_violations_agree_with_the_reported_polynomial_minimum():
    trajs = _random_vehicles()
    lowest = checks.separation(trajs, SEPARATION)["min_ratio_poly"]
    assert not any(checks.polynomial_violations(trajs, SEPARATION, threshold=lowest).values())
    violations = checks.polynomial_violations(trajs, SEPARATION, threshold=lowest + 1e-9)
    assert sum(len(v) for v in violations.values()) == 2  # the closest pair, once for each vehicle


def test_polishing_finds_a_near_miss_between_samples():
    # two straight crossings 0.013 s out of phase: the closest approach falls between dense samples
    a = _from_curve("a", lambda s: np.vstack([-10.0 + 20.0 * s, np.zeros_like(s)]), 10.0)
    b = _from_curve("b", lambda s: np.vstack([np.zeros_like(s), -10.0 + 20.0 * s]), 10.0, t0=0.013)
    out = checks.separation([a, b], SEPARATION, points_per_interval=5)
    # r_a − r_b = (u, 0.026 − u) with u = 2t − 10: minimum √2·0.013 at t = 5.0065
    np.testing.assert_allclose(out["pairs"]["a-b"]["segment"], np.sqrt(2) * 0.013, rtol=1e-2)
    np.testing.assert_allclose(out["pairs"]["a-b"]["time_of_min"], 5.0065, atol=1e-3)


def test_polynomials_dipping_between_evaluation_points_are_reported_for_both_vehicles():
    a, b = bumped_pair()
    out = checks.separation([a, b], SEPARATION)
    assert out["min_ratio"] >= 1.0  # what the paper's constraints see
    np.testing.assert_allclose(out["min_ratio_poly"], 0.85, atol=1e-4)
    np.testing.assert_allclose(out["pairs"]["a-b"]["time_of_min_poly"], 3.0, atol=0.03)
    violations = checks.polynomial_violations([a, b], SEPARATION)
    assert set(violations) == {"a", "b"}
    assert len(violations["a"]) == 1 and len(violations["b"]) == 1  # thinned: one per interval and pair
    np.testing.assert_allclose(violations["a"], [3.0], atol=0.03)
    assert checks.interval_of(a, np.array(violations["a"])).tolist() == [1]
    assert checks.interval_of(b, np.array(violations["b"])).tolist() == [0]
    assert checks.polynomial_violations([a, b], SEPARATION, threshold=0.8) == {"a": [], "b": []}
    assert checks.polynomial_violations([a, b], None) == {"a": [], "b": []}


def test_violations_in_several_intervals_are_reported_per_interval():
    # c flies 1.1 below a: a's polynomial bulges about 0.36 towards it in intervals 0 and 2
    a, b = bumped_pair()
    c = _from_curve("c", lambda s: np.vstack([SPEED * 12.0 * s, np.full_like(s, -1.1)]), 12.0)
    violations = checks.polynomial_violations([a, b, c], SEPARATION)
    assert checks.interval_of(a, np.array(violations["a"])).tolist() == [0, 1, 2]
    assert checks.interval_of(c, np.array(violations["c"])).tolist() == [0, 2]
    assert np.all(np.diff(violations["a"]) > 0)


def test_polynomial_inside_an_obstacle_is_a_violation_while_it_exists():
    a, _ = bumped_pair()
    disk = ObstacleSpec("d", "disk", ("x", "y"), np.array([SPEED * 3.0, 0.3]), np.array([0.2]), None, np.zeros(2))
    out = checks.obstacle_incursion([a], (disk,))
    entry = out["obstacles"]["a/d"]
    assert entry["segment"] == 0.0  # the straight segments stay on y = 0, 0.3 from the centre
    assert 0.45 <= entry["poly"] <= 0.5  # the bump reaches 0.1 from the centre at t = 3, between samples
    np.testing.assert_allclose(entry["time_of_max_poly"], 3.0, atol=0.03)
    violations = checks.polynomial_violations([a], None, (disk,))
    assert checks.interval_of(a, np.array(violations["a"])).tolist() == [1]
    later = ObstacleSpec("d", "disk", ("x", "y"), disk.center, disk.size, (5.0, 8.0), np.zeros(2))
    assert checks.polynomial_violations([a], None, (later,)) == {"a": []}
    assert checks.obstacle_incursion([a], (later,))["obstacles"]["a/d"]["poly"] == 0.0
    gone = ObstacleSpec("d", "disk", ("x", "y"), disk.center, disk.size, (50.0, 80.0), np.zeros(2))
    assert checks.obstacle_incursion([a], (gone,))["obstacles"]["a/d"]["time_of_max_poly"] is None
