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
    out = checks.separation([a, b], sep, n=20001)
    # r_a - r_b = (t - 5, 5 - t): distance sqrt(2)|t - 5|, zero at t = 5
    assert out["min_ratio"] < 1e-3 and out["min_ratio_poly"] < 1e-3
    b_late = _uniform("b", (5.0, -5.0), (0.0, 1.0), 10.0, t0=3.0)
    out = checks.separation([a, b_late], sep, n=20001)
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
