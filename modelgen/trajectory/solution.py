"""A trajectory in user units (a guess or a solution) and its two interpolants.

The *polynomial* interpolant is the collocation polynomial of each element; the *straight-segment*
interpolant joins the evaluation points linearly in time, which is what the paper's inter-sample
guarantee covers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modelgen.trajectory.nodes import Grid
from modelgen.trajectory.vehicles import VehicleModel


@dataclass
class Trajectory:
    """States at the shared nodes ``X`` (nx × n_nodes) and controls per slot ``U`` (nu × n_colloc).

    ``eval_s``: the evaluation points in normalised time, when they differ from the grid's.
    """

    name: str
    model: VehicleModel
    params: dict[str, float]
    grid: Grid
    t0: float
    T: float
    X: np.ndarray
    U: np.ndarray
    eval_s: np.ndarray | None = None

    @property
    def eval_fractions(self) -> np.ndarray:
        """This vehicle's evaluation points in normalised time (the grid's uniform ones unless refined)."""
        return self.grid.eval_s if self.eval_s is None else self.eval_s

    @property
    def tf(self) -> float:
        return self.t0 + self.T

    def s_of(self, t: np.ndarray) -> np.ndarray:
        return np.clip((np.asarray(t, float) - self.t0) / self.T, 0.0, 1.0)

    def exists(self, t: np.ndarray) -> np.ndarray:
        """Mask of the times within this vehicle's horizon ``[t0, tf]``."""
        t = np.asarray(t, float)
        return (t >= self.t0 - 1e-9) & (t <= self.tf + 1e-9)

    @property
    def node_times(self) -> np.ndarray:
        return self.t0 + self.grid.node_s * self.T

    @property
    def eval_times(self) -> np.ndarray:
        return self.t0 + self.eval_fractions * self.T

    def axis_rows(self, axes: tuple[str, ...]) -> list[int]:
        return [self.model.state_names.index(a) for a in axes]

    def states_at(self, t: np.ndarray) -> np.ndarray:
        """Polynomial interpolant of all states at times ``t`` (nx × len(t))."""
        return self.X @ self.grid.state_matrix(self.s_of(t)).T

    def controls_at(self, t: np.ndarray) -> np.ndarray:
        """Polynomial interpolant of the controls (within each element) at times ``t``."""
        return self.U @ self.grid.control_matrix(self.s_of(t)).T

    def eval_states(self) -> np.ndarray:
        """States at the evaluation points (nx × ne)."""
        return self.X @ self.grid.state_matrix(self.eval_fractions).T

    def poly_positions(self, t: np.ndarray, axes: tuple[str, ...]) -> np.ndarray:
        return self.states_at(t)[self.axis_rows(axes)]

    def segment_positions(self, t: np.ndarray, axes: tuple[str, ...]) -> np.ndarray:
        """Straight segments between evaluation points, linear in time."""
        pts = self.eval_states()[self.axis_rows(axes)]
        return np.array([np.interp(t, self.eval_times, p) for p in pts])
