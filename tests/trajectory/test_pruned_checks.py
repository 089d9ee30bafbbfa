"""The pruned pairwise checks report exactly what sampling every pair does: minima, times, violations."""
import numpy as np
import pytest

from modelgen.trajectory import checks
from modelgen.trajectory.nodes import make_grid
from modelgen.trajectory.scenario import SeparationSpec
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.vehicles import PLANAR, POINT_MASS_3D

GRIDS = (make_grid(2, 5, 7), make_grid(3, 6, 5, "lgl"))


def _vehicle(name, rng, dim, t0, T, grid, spread, wiggle):
    """A wiggly trajectory across a square of side ``2·spread`` (3-D: a point-mass aircraft's states)."""
    start, goal = rng.uniform(-spread, spread, dim), rng.uniform(-spread, spread, dim)
    s = grid.node_s
    positions = start[:, None] + (goal - start)[:, None] * s + rng.normal(0.0, wiggle, (dim, grid.n_nodes))
    model = PLANAR if dim == 2 else POINT_MASS_3D
    X = np.vstack([positions, np.zeros((len(model.state_names) - dim, grid.n_nodes))])
    eval_s = None
    if rng.uniform() < 0.5:   # refined, non-uniform evaluation points
        eval_s = np.unique(np.concatenate([grid.eval_s, rng.uniform(0, 1, rng.integers(1, 6))]))
    return Trajectory(name, model, model.params, grid, t0, T, X, np.zeros((len(model.control_names), grid.n_colloc)),
                      eval_s)


def _crowd(seed, count, dim=2, spread=12.0, wiggle=0.6):
    """Vehicles of both grids with staggered starts: some meet, many pass far apart, two never coexist."""
    rng = np.random.default_rng(seed)
    trajs = [_vehicle(f"v{k}", rng, dim, rng.uniform(0, 10), rng.uniform(5, 15), GRIDS[k % 2], spread, wiggle)
             for k in range(count)]
    trajs += [_vehicle("late", rng, dim, 500.0, 8.0, GRIDS[0], spread, wiggle),
              _vehicle("later", rng, dim, 600.0, 8.0, GRIDS[1], spread, wiggle)]
    return trajs


SPECS = [("disk", 2), ("box", 2), ("disk", 3), ("box", 3)]


def _spec(shape, dim, distance=1.0):
    return SeparationSpec(shape, distance, ("x", "y", "h")[:dim] if dim == 3 else ("x", "y"), False, 0.0)


@pytest.mark.parametrize("shape,dim", SPECS)
def test_pruned_separation_equals_sampling_every_pair(shape, dim):
    for seed in range(3):
        trajs = _crowd(seed, 14, dim)
        spec = _spec(shape, dim)
        pruned, every = checks.separation(trajs, spec), checks.separation(trajs, spec, index=False)
        assert pruned == every
        assert pruned["pairs"]["v0-late"]["poly"] == float("inf")
        poly = np.array([entry["poly"] for entry in every["pairs"].values()])
        assert np.isfinite(poly).sum() > 20 and np.nanmax(poly[np.isfinite(poly)]) > 5.0   # far pairs too


@pytest.mark.parametrize("shape,dim", SPECS)
def test_pruned_violations_equal_sampling_every_pair_at_any_threshold(shape, dim):
    trajs = _crowd(11, 14, dim)
    spec = _spec(shape, dim)
    minima = sorted(entry["poly"] for entry in checks.separation(trajs, spec, index=False)["pairs"].values())
    for threshold in (minima[0], minima[0] + 1e-9, minima[3], 0.99, 2.0, 6.0):
        pruned = checks.polynomial_violations(trajs, spec, threshold=threshold)
        assert pruned == checks.polynomial_violations(trajs, spec, threshold=threshold, index=False)
    assert not any(checks.polynomial_violations(trajs, spec, threshold=minima[0]).values())
    assert any(checks.polynomial_violations(trajs, spec, threshold=minima[3]).values())


def test_one_vehicle_and_vehicles_that_never_coexist():
    rng = np.random.default_rng(5)
    alone = [_vehicle("a", rng, 2, 0.0, 10.0, GRIDS[0], 5.0, 0.3)]
    spec = _spec("disk", 2)
    assert checks.separation(alone, spec) == checks.separation(alone, spec, index=False)
    assert checks.separation(alone, spec)["pairs"] == {}
    apart = [_vehicle(f"v{k}", rng, 2, 100.0 * k, 10.0, GRIDS[k % 2], 5.0, 0.3) for k in range(4)]
    out = checks.separation(apart, spec)
    assert out == checks.separation(apart, spec, index=False)
    assert all(entry["poly"] == float("inf") and entry["time_of_min_poly"] is None for entry in out["pairs"].values())


def test_pairs_side_by_side_at_exactly_the_threshold():
    """Parallel straight flights exactly one distance apart: every sample sits on the threshold."""
    grid = GRIDS[0]
    s = grid.node_s
    trajs = []
    for k in range(6):
        positions = np.vstack([-10.0 + 20.0 * s, np.full_like(s, 2.0 * k)])
        trajs.append(Trajectory(f"v{k}", PLANAR, PLANAR.params, grid, 0.0, 10.0,
                                np.vstack([positions, np.zeros_like(positions)]), np.zeros((2, grid.n_colloc))))
    for shape in ("disk", "box"):
        spec = _spec(shape, 2, distance=2.0)
        out = checks.separation(trajs, spec)
        assert out == checks.separation(trajs, spec, index=False)
        assert out["min_ratio_poly"] == pytest.approx(1.0, abs=1e-12)
        for threshold in (1.0, np.nextafter(1.0, 2.0), 2.0):
            assert (checks.polynomial_violations(trajs, spec, threshold=threshold)
                    == checks.polynomial_violations(trajs, spec, threshold=threshold, index=False))


def test_interpolants_evaluate_each_time_independently_of_the_others():
    trajs = _crowd(2, 3)
    curve = checks.Interpolant(trajs[0], ("x", "y"))
    t = np.random.default_rng(0).uniform(trajs[0].t0 - 1.0, trajs[0].tf + 1.0, 3001)
    every = curve(t)
    for part in (slice(0, 1), slice(5, 17), slice(100, 2900, 7)):
        np.testing.assert_array_equal(curve(t[part]), every[:, part])
    np.testing.assert_allclose(every, trajs[0].poly_positions(t, ("x", "y")), rtol=0, atol=1e-12)


@pytest.mark.parametrize("shape,dim", SPECS)
def test_lower_bounds_from_nearby_pieces_equal_those_from_every_piece(shape, dim):
    trajs = _crowd(21, 16, dim)
    spec = _spec(shape, dim)
    curves = [checks.Interpolant(tr, spec.axes) for tr in trajs]
    first, second = np.triu_indices(len(trajs), 1)
    for threshold in (0.5, 2.0, np.inf):
        near = checks._lower_bounds(curves, checks.zone_shape(spec), first, second, threshold)
        every = checks._lower_bounds(curves, checks.zone_shape(spec), first, second, threshold, index=False)
        np.testing.assert_array_equal(near, every)
        assert np.isfinite(every).sum() > 20
