"""Collocation nodes and the barycentric matrices built on them.

Everything here is plain numpy and independent of the modelling layer: the nodes of one element
(Chebyshev– or Legendre–Gauss–Lobatto), the differentiation matrix from barycentric weights
(Berrut & Trefethen, the paper's ref. [14]), Lagrange interpolation matrices, and the layout of
several elements over the normalised horizon ``s ∈ [0, 1]`` with shared boundary nodes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre

NODE_FAMILIES = ("cgl", "lgl")


def cgl_nodes(n: int) -> np.ndarray:
    """Chebyshev–Gauss–Lobatto nodes ``τ_i = −cos(π i / (n − 1))`` on [−1, 1], ascending."""
    if n < 2:
        raise ValueError("a Lobatto family needs at least 2 nodes")
    return -np.cos(np.pi * np.arange(n) / (n - 1))


def lgl_nodes(n: int) -> np.ndarray:
    """Legendre–Gauss–Lobatto nodes: ±1 and the roots of ``P'_{n−1}``, ascending."""
    if n < 2:
        raise ValueError("a Lobatto family needs at least 2 nodes")
    coef = np.zeros(n)
    coef[-1] = 1.0
    interior = legendre.legroots(legendre.legder(coef)) if n > 2 else np.empty(0)
    return np.concatenate(([-1.0], np.sort(interior.real), [1.0]))


def element_nodes(n: int, family: str = "cgl") -> np.ndarray:
    """The ``n`` nodes of one element on [−1, 1] for ``family`` ("cgl" or "lgl")."""
    if family == "cgl":
        return cgl_nodes(n)
    if family == "lgl":
        return lgl_nodes(n)
    raise ValueError(f"unknown node family {family!r}; choose one of {', '.join(NODE_FAMILIES)}")


def barycentric_weights(tau: np.ndarray) -> np.ndarray:
    """Weights ``w_j = 1 / Π_{k≠j} (τ_j − τ_k)``, normalised to max |w| = 1 for conditioning."""
    diff = tau[:, None] - tau[None, :]
    np.fill_diagonal(diff, 1.0)
    w = 1.0 / np.prod(diff, axis=1)
    return w / np.max(np.abs(w))


def differentiation_matrix(tau: np.ndarray) -> np.ndarray:
    """``D_ij = (w_j / w_i) / (τ_i − τ_j)``, ``D_ii = −Σ_{j≠i} D_ij``: exact on polynomials of degree < n."""
    w = barycentric_weights(tau)
    diff = tau[:, None] - tau[None, :]
    np.fill_diagonal(diff, 1.0)
    d = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(d, -d.sum(axis=1))
    return d


def interpolation_matrix(tau: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Rows of Lagrange basis values at ``points`` (barycentric form); exact where a point is a node."""
    points = np.asarray(points, dtype=float)
    w = barycentric_weights(tau)
    diff = points[:, None] - tau[None, :]
    exact = np.isclose(diff, 0.0, atol=1e-14)
    safe = np.where(exact, 1.0, diff)
    terms = w[None, :] / safe
    mat = terms / terms.sum(axis=1, keepdims=True)
    hit = exact.any(axis=1)
    mat[hit] = exact[hit].astype(float)
    return mat


@dataclass(frozen=True)
class Grid:
    """Several elements over ``s ∈ [0, 1]`` with shared boundary nodes, plus evaluation points.

    ``node_s`` are the distinct state nodes (``n_el·(nc−1)+1``); ``elem_nodes[e]`` their indices in
    element ``e``. Controls live per element node (they may jump at element boundaries), flattened
    as ``e·nc + i``. ``E_state`` (``ne × n_nodes``) and ``E_control`` (``ne × n_el·nc``) give values
    at the uniform evaluation points ``eval_s`` as linear maps of the node values, as (8)–(9).
    """

    family: str
    nc: int
    bounds: np.ndarray
    tau: np.ndarray
    D: np.ndarray
    node_s: np.ndarray
    elem_nodes: np.ndarray
    eval_s: np.ndarray
    E_state: np.ndarray
    E_control: np.ndarray

    @property
    def n_el(self) -> int:
        return len(self.bounds) - 1

    @property
    def n_nodes(self) -> int:
        return len(self.node_s)

    @property
    def n_colloc(self) -> int:
        """Number of (element, node) collocation slots: one dynamics row per state each."""
        return self.n_el * self.nc

    @property
    def ne(self) -> int:
        return len(self.eval_s)

    @property
    def half_widths(self) -> np.ndarray:
        """``Δs_e / 2`` per collocation slot: the chain-rule factor ``ds/dτ``."""
        return np.repeat(np.diff(self.bounds) / 2.0, self.nc)

    @property
    def colloc_nodes(self) -> np.ndarray:
        """State-node index of every collocation slot (``elem_nodes`` flattened)."""
        return self.elem_nodes.reshape(-1)

    def collocation_D(self) -> np.ndarray:
        """Differentiation rows for every collocation slot over the shared state nodes (``n_colloc × n_nodes``)."""
        mat = np.zeros((self.n_colloc, self.n_nodes))
        rows = np.arange(self.n_colloc).reshape(self.n_el, self.nc)
        mat[rows[:, :, None], self.elem_nodes[:, None, :]] = self.D[None, :, :]
        return mat

    def collocation_local(self) -> tuple[np.ndarray, np.ndarray]:
        """``collocation_D`` without its structural zeros: node columns and weights, ``n_colloc × nc`` each."""
        return np.repeat(self.elem_nodes, self.nc, axis=0), np.tile(self.D, (self.n_el, 1))

    def state_local(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sparse form of ``state_matrix(s)``: the ``nc`` node columns of each point and their weights."""
        return local_basis(self.bounds, self.tau, self.elem_nodes, s)

    def control_local(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sparse form of ``control_matrix(s)``."""
        return local_basis(self.bounds, self.tau, np.arange(self.n_colloc).reshape(self.n_el, self.nc), s)

    def state_matrix(self, s: np.ndarray) -> np.ndarray:
        """Interpolation matrix (``len(s) × n_nodes``) from state nodes to arbitrary ``s``."""
        return layout_matrix(self.bounds, self.tau, self.elem_nodes, self.n_nodes, s)

    def control_matrix(self, s: np.ndarray) -> np.ndarray:
        """Interpolation matrix (``len(s) × n_colloc``) from control slots to arbitrary ``s``."""
        slots = np.arange(self.n_colloc).reshape(self.n_el, self.nc)
        return layout_matrix(self.bounds, self.tau, slots, self.n_colloc, s)


def element_of(bounds: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Element index of each ``s`` for element ``bounds`` (boundary points go to the later element)."""
    n_el = len(bounds) - 1
    return np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, n_el - 1)


def local_basis(bounds: np.ndarray, tau: np.ndarray, columns: np.ndarray,
                s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each ``s``: the columns of its element (``columns[e]``) and the Lagrange basis there."""
    s = np.asarray(s, dtype=float)
    elem = element_of(bounds, s)
    lo, hi = bounds[elem], bounds[elem + 1]
    return columns[elem], interpolation_matrix(tau, 2.0 * (s - lo) / (hi - lo) - 1.0)


def layout_matrix(bounds: np.ndarray, tau: np.ndarray, columns: np.ndarray, width: int,
                  s: np.ndarray) -> np.ndarray:
    """Interpolation rows at ``s``: element ``e``'s Lagrange basis scattered into ``columns[e]``."""
    cols, weights = local_basis(bounds, tau, columns, s)
    mat = np.zeros((len(cols), width))
    np.put_along_axis(mat, cols, weights, axis=1)
    return mat


def make_grid(n_el: int, nc: int, ne: int, family: str = "cgl",
              fractions: np.ndarray | None = None) -> Grid:
    """Build the :class:`Grid` for ``n_el`` elements of ``nc`` nodes and ``ne`` uniform evaluation points."""
    if n_el < 1 or ne < 2:
        raise ValueError("need at least one element and two evaluation points")
    frac = np.full(n_el, 1.0 / n_el) if fractions is None else np.asarray(fractions, float)
    if len(frac) != n_el or np.any(frac <= 0):
        raise ValueError("element fractions must be positive, one per element")
    bounds = np.concatenate(([0.0], np.cumsum(frac / frac.sum())))
    bounds[-1] = 1.0
    tau = element_nodes(nc, family)
    elem_nodes = np.arange(n_el)[:, None] * (nc - 1) + np.arange(nc)[None, :]
    lo, hi = bounds[:-1, None], bounds[1:, None]
    node_s = np.empty(n_el * (nc - 1) + 1)
    node_s[elem_nodes] = lo + (tau[None, :] + 1.0) / 2.0 * (hi - lo)
    eval_s = np.linspace(0.0, 1.0, ne)
    slots = np.arange(n_el * nc).reshape(n_el, nc)
    return Grid(family, nc, bounds, tau, differentiation_matrix(tau), node_s, elem_nodes, eval_s,
                layout_matrix(bounds, tau, elem_nodes, len(node_s), eval_s),
                layout_matrix(bounds, tau, slots, n_el * nc, eval_s))
