"""Collocation nodes: differentiation and interpolation are exact on low-degree polynomials."""
import numpy as np
import pytest

from modelgen.trajectory.nodes import (cgl_nodes, differentiation_matrix, interpolation_matrix,
                                       lgl_nodes, make_grid)


@pytest.mark.parametrize("family", ["cgl", "lgl"])
@pytest.mark.parametrize("nc", [3, 5, 7, 12])
def test_differentiation_exact_below_degree_nc(family, nc):
    tau = cgl_nodes(nc) if family == "cgl" else lgl_nodes(nc)
    d = differentiation_matrix(tau)
    rng = np.random.default_rng(nc)
    for degree in range(nc):
        c = rng.normal(size=degree + 1)
        p = np.polynomial.Polynomial(c)
        np.testing.assert_allclose(d @ p(tau), p.deriv()(tau), atol=1e-9 * max(1, np.abs(c).sum()) * nc**2)


@pytest.mark.parametrize("family", ["cgl", "lgl"])
def test_interpolation_reproduces_polynomials(family):
    nc = 6
    tau = cgl_nodes(nc) if family == "cgl" else lgl_nodes(nc)
    pts = np.linspace(-1, 1, 23)
    e = interpolation_matrix(tau, pts)
    p = np.polynomial.Polynomial([0.3, -1.0, 2.0, 0.5, -0.7, 1.1])
    np.testing.assert_allclose(e @ p(tau), p(pts), atol=1e-12)
    np.testing.assert_allclose(e.sum(axis=1), 1.0, atol=1e-13)


def test_nodes_are_lobatto():
    np.testing.assert_allclose(cgl_nodes(3), [-1, 0, 1], atol=1e-15)
    np.testing.assert_allclose(lgl_nodes(4), [-1, -1 / np.sqrt(5), 1 / np.sqrt(5), 1], atol=1e-14)


@pytest.mark.parametrize("family", ["cgl", "lgl"])
def test_multi_element_grid_is_exact_per_element(family):
    g = make_grid(n_el=3, nc=5, ne=11, family=family)
    assert g.n_nodes == 13 and g.n_colloc == 15
    np.testing.assert_allclose(g.node_s[[0, 4, 8, 12]], [0, 1 / 3, 2 / 3, 1])
    p = np.polynomial.Polynomial([1.0, -2.0, 0.5, 3.0, -1.0])
    # states: exact at evaluation points for a polynomial of degree nc-1 on the whole horizon
    np.testing.assert_allclose(g.E_state @ p(g.node_s), p(g.eval_s), atol=1e-12)
    # controls: values per slot, same polynomial
    slot_s = g.node_s[g.colloc_nodes]
    np.testing.assert_allclose(g.E_control @ p(slot_s), p(g.eval_s), atol=1e-12)
    # d/ds = (2/Δs) D: collocation rows differentiate per element
    dp = g.collocation_D() @ p(g.node_s) / g.half_widths
    np.testing.assert_allclose(dp, p.deriv()(slot_s), atol=1e-9)


def test_grid_rejects_bad_input():
    with pytest.raises(ValueError):
        make_grid(0, 5, 7)
    with pytest.raises(ValueError):
        make_grid(2, 5, 7, family="gauss")
