"""Convex exclusion sets and their polar sets (Patel & Goulart, the paper's ref. [8]).

A point ``z`` lies outside the interior of a convex set ``C`` (origin inside) exactly when some
``y ∈ C°`` has ``yᵀz ≥ 1``. Each set here offers the numeric pieces the checks and initial guesses
need (``gauge``, ``support``, ``best_dual``) and ``polar_rows``, the rows ``g(y) ≤ 0`` that define
``C°``. ``polar_rows`` is written once for numpy arrays and modelgen expressions alike, so the
unit tests check the very rows the NLP receives.

Duals are laid out with their components on the last axis: shape ``(M, d)``.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

import modelgen as mg


@dataclass(frozen=True)
class Polytope:
    """A convex polytope given by its vertices (centred: the origin is interior). Boxes are polytopes."""

    vertices: np.ndarray

    @property
    def dim(self) -> int:
        return self.vertices.shape[1]

    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(a, 1)`` with ``C = {x : a x ≤ 1}``: the polar set's vertices."""
        if self.dim == 1:
            v = self.vertices[:, 0]
            return np.array([[1.0 / v.max()], [1.0 / v.min()]]), np.ones(2)
        hull = ConvexHull(self.vertices)
        normal, offset = hull.equations[:, :-1], hull.equations[:, -1]
        if np.any(offset >= 0):
            raise ValueError("the polytope must contain the origin in its interior")
        return normal / -offset[:, None], np.ones(len(offset))

    def gauge(self, x: np.ndarray) -> np.ndarray:
        """Minkowski gauge over the last axis: < 1 inside, 1 on the boundary, > 1 outside."""
        a, _ = self.halfspaces()
        return np.max(x @ a.T, axis=-1)

    def support(self, y: np.ndarray) -> np.ndarray:
        """``h_C(y) = max_v vᵀy``."""
        return np.max(y @ self.vertices.T, axis=-1)

    def best_dual(self, d: np.ndarray) -> np.ndarray:
        """``argmax_{y ∈ C°} yᵀd`` (a polar vertex), so that ``yᵀd = gauge(d)``."""
        a, _ = self.halfspaces()
        return a[np.argmax(d @ a.T, axis=-1)]


def box(half_widths: np.ndarray) -> Polytope:
    """The axis-aligned box ``|x_i| ≤ h_i`` as a polytope (``2^m`` vertices)."""
    h = np.asarray(half_widths, dtype=float)
    signs = np.array(list(product((-1.0, 1.0), repeat=len(h))))
    return Polytope(signs * h)


@dataclass(frozen=True)
class Ball:
    """The Euclidean ball (a disk in the plane) of ``radius`` in ``dim`` dimensions."""

    radius: float
    dim: int

    def gauge(self, x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(x, axis=-1) / self.radius

    def support(self, y: np.ndarray) -> np.ndarray:
        return self.radius * np.linalg.norm(y, axis=-1)

    def best_dual(self, d: np.ndarray) -> np.ndarray:
        norm = np.linalg.norm(d, axis=-1, keepdims=True)
        return d / (self.radius * np.where(norm > 0, norm, 1.0))


Shape = Polytope | Ball

TIME_MODES = ("none", "free", "window")


@dataclass(frozen=True)
class SpaceTimeSet:
    """``C = A × time-part`` in (space, time), for the three time parts the paper uses.

    - ``"none"``: the set is ``A × R`` (a permanent obstacle): polar ``A° × {0}``, so the dual has
      no time component at all;
    - ``"free"``: the set is ``A × {0}`` (vehicle–vehicle conflict, (20)–(23)): polar ``A° × R``;
    - ``"window"``: ``A × [−w, w]`` (an obstacle with a time window): ``h_A(y_s) + w|y_t| ≤ 1``.
    """

    space: Shape
    time_mode: str = "none"
    half_window: float = 0.0

    def __post_init__(self) -> None:
        if self.time_mode not in TIME_MODES:
            raise ValueError(f"time_mode must be one of {TIME_MODES}")
        if self.time_mode == "window" and not self.half_window > 0:
            raise ValueError("a time window needs a positive half-width")

    @property
    def dual_dim(self) -> int:
        return self.space.dim + (self.time_mode != "none")

    @property
    def n_aux(self) -> int:
        """Auxiliary variables per dual (``s ≥ |y_t|`` for a ball with a time window)."""
        return 1 if isinstance(self.space, Ball) and self.time_mode == "window" else 0

    def contains(self, z: np.ndarray) -> np.ndarray:
        """Geometric membership of ``z`` (space, then time if the dual has a time axis)."""
        inside = self.space.gauge(z[..., : self.space.dim]) <= 1.0
        if self.time_mode == "free":
            return inside & (z[..., -1] == 0.0)
        if self.time_mode == "window":
            return inside & (np.abs(z[..., -1]) <= self.half_window)
        return inside

    def polar_value(self, y: np.ndarray) -> np.ndarray:
        """``h_C(y)``: ``y ∈ C°`` iff this is ≤ 1 (the time part is free in the ``"free"`` mode)."""
        value = self.space.support(y[..., : self.space.dim])
        if self.time_mode == "window":
            value = value + self.half_window * np.abs(y[..., -1])
        return value

    def best_dual(self, z: np.ndarray) -> np.ndarray:
        """A dual on the boundary of ``C°`` separating ``z`` as well as possible (for initial guesses)."""
        ys = self.space.best_dual(z[..., : self.space.dim])
        if self.time_mode == "none":
            return ys
        zero = np.zeros(ys.shape[:-1] + (1,))
        if self.time_mode == "free":
            return np.concatenate([ys, zero], axis=-1)
        spatial = np.concatenate([ys, zero], axis=-1)
        temporal = np.concatenate([np.zeros_like(ys), np.sign(z[..., -1:]) / self.half_window], axis=-1)
        use_time = (np.abs(z[..., -1]) / self.half_window > self.space.gauge(z[..., : self.space.dim]))
        return np.where(use_time[..., None], temporal, spatial)

    def polar_rows(self, y: Any, aux: Any = None) -> list[tuple[str, Any]]:
        """Rows ``(label, g)`` with ``g ≤ 0`` on ``C°``; ``y`` has shape ``(M, dual_dim)``."""
        space = self.space
        if isinstance(space, Polytope):
            verts = space.vertices
            if self.time_mode == "window":
                w = self.half_window
                verts = np.vstack([np.hstack([verts, np.full((len(verts), 1), s * w)]) for s in (-1.0, 1.0)])
                return [("facet", mg.dot(verts, y) - 1.0)]
            return [("facet", mg.dot(np.hstack([verts, np.zeros((len(verts), self.dual_dim - space.dim))]), y) - 1.0)]
        ys = y[:, : space.dim]
        norm2 = mg.sum(ys * ys, axis=-1)
        if self.time_mode != "window":
            return [("ball", space.radius**2 * norm2 - 1.0)]
        w, s, yt = self.half_window, aux[:, 0], y[:, space.dim]
        return [
            ("ball", space.radius**2 * norm2 - (1.0 - w * s) ** 2),
            ("window", w * s - 1.0),
            ("abs_hi", yt - s),
            ("abs_lo", -yt - s),
        ]
