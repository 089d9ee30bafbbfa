"""Vehicle models: dynamics ``f``, state/control names and units, bounds and path constraints.

Each model is one :class:`VehicleModel` value; ``register_model`` adds a new one, after which a
scenario file can name it. ``dynamics`` and ``path`` are written with ``mg.sin``/``mg.cos``/...,
which accept numpy arrays as well as modelgen expressions, so the same function builds the NLP
and drives the SciPy re-integration. They take ``x`` and ``u`` indexable by state/control number
(``x[0]`` is the first state over all instances) and the parameter dict ``p``, in user units.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

import modelgen as mg

INF = float("inf")


@dataclass(frozen=True)
class Quantity:
    """A state or control: its name, unit and scaling ``ref · L^dims[0] · T^dims[1]``."""

    name: str
    unit: str
    dims: tuple[int, int] = (0, 0)
    ref: float = 1.0

    def scale(self, length: float, time: float) -> float:
        """Size of one scaled unit of this quantity, in user units."""
        return self.ref * length ** self.dims[0] * time ** self.dims[1]


Bounds = dict[str, tuple[float, float]]


@dataclass(frozen=True)
class VehicleModel:
    """One vehicle type. ``path`` returns named expressions that must be ``≤ 0`` (normalised, order one);
    ``effort`` (optional) an order-one control-effort density per slot, for the optional effort term
    (default: the sum of squared scaled controls)."""

    name: str
    description: str
    states: tuple[Quantity, ...]
    controls: tuple[Quantity, ...]
    position: tuple[str, ...]
    params: dict[str, float]
    dynamics: Callable[[Any, Any, dict[str, float]], list[Any]]
    bounds: Callable[[dict[str, float]], Bounds]
    from_path: Callable[[np.ndarray, np.ndarray, dict[str, float]], tuple[np.ndarray, np.ndarray]]
    path: Callable[[Any, Any, dict[str, float]], dict[str, Any]] = field(default=lambda x, u, p: {})
    speed: Callable[[dict[str, float]], float] = field(default=lambda p: 1.0)
    effort: Callable[[Any, dict[str, float]], Any] | None = None

    @property
    def state_names(self) -> list[str]:
        return [q.name for q in self.states]

    @property
    def control_names(self) -> list[str]:
        return [q.name for q in self.controls]

    @property
    def position_index(self) -> list[int]:
        return [self.state_names.index(n) for n in self.position]

    def merged_params(self, overrides: dict[str, float] | None) -> dict[str, float]:
        """Default parameters updated with a scenario's values (unknown names are rejected)."""
        overrides = overrides or {}
        unknown = sorted(set(overrides) - set(self.params))
        if unknown:
            raise KeyError(unknown[0])
        return {**self.params, **overrides}


MODELS: dict[str, VehicleModel] = {}


def register_model(model: VehicleModel) -> VehicleModel:
    """Make ``model`` available to scenario files under ``model.name``."""
    MODELS[model.name] = model
    return model


def get_model(name: str) -> VehicleModel:
    """The registered model called ``name`` (KeyError lists the known ones)."""
    if name not in MODELS:
        raise KeyError(f"unknown vehicle model {name!r}; known: {', '.join(sorted(MODELS))}")
    return MODELS[name]


def _derivatives(t: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of a sampled path ``r`` (dims × N)."""
    v = np.gradient(r, t, axis=1)
    return v, np.gradient(v, t, axis=1)


# --- planar double integrator ------------------------------------------------------------------

def _di_dynamics(x: Any, u: Any, p: dict[str, float]) -> list[Any]:
    return [x[2], x[3], u[0], u[1]]


def _di_path(x: Any, u: Any, p: dict[str, float]) -> dict[str, Any]:
    return {
        "speed": (x[2] ** 2 + x[3] ** 2) / p["vmax"] ** 2 - 1.0,
        "accel": (u[0] ** 2 + u[1] ** 2) / p["amax"] ** 2 - 1.0,
    }


def _di_bounds(p: dict[str, float]) -> Bounds:
    v, a = p["vmax"], p["amax"]
    return {"vx": (-v, v), "vy": (-v, v), "ax": (-a, a), "ay": (-a, a)}


def _di_from_path(t: np.ndarray, r: np.ndarray, p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    v, a = _derivatives(t, r)
    return np.vstack([r, v]), a


PLANAR = register_model(VehicleModel(
    name="planar",
    description="double integrator in the plane; speed and acceleration limited by smooth constraints",
    states=(Quantity("x", "m", (1, 0)), Quantity("y", "m", (1, 0)),
            Quantity("vx", "m/s", (1, -1)), Quantity("vy", "m/s", (1, -1))),
    controls=(Quantity("ax", "m/s^2", (1, -2)), Quantity("ay", "m/s^2", (1, -2))),
    position=("x", "y"),
    params={"vmax": 10.0, "amax": 3.0},
    dynamics=_di_dynamics, path=_di_path, bounds=_di_bounds, from_path=_di_from_path,
    speed=lambda p: p["vmax"],
))


# --- constant-altitude aircraft (cannot stop) --------------------------------------------------

def _ac_dynamics(x: Any, u: Any, p: dict[str, float]) -> list[Any]:
    return [x[2] * mg.cos(x[3]), x[2] * mg.sin(x[3]), u[0], u[1]]


def _ac_bounds(p: dict[str, float]) -> Bounds:
    return {"V": (p["vmin"], p["vmax"]), "acc": (-p["amax"], p["amax"]),
            "turn": (-p["turn_max"], p["turn_max"])}


def _ac_from_path(t: np.ndarray, r: np.ndarray, p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    v, _ = _derivatives(t, r)
    speed = np.clip(np.hypot(v[0], v[1]), p["vmin"], p["vmax"])
    heading = np.unwrap(np.arctan2(v[1], v[0]))
    return np.vstack([r, speed, heading]), np.vstack([np.gradient(speed, t), np.gradient(heading, t)])


PLANAR_AIRCRAFT = register_model(VehicleModel(
    name="planar_aircraft",
    description="constant-altitude aircraft: speed V in [vmin, vmax], heading psi, bounded acceleration and turn rate",
    states=(Quantity("x", "m", (1, 0)), Quantity("y", "m", (1, 0)),
            Quantity("V", "m/s", (1, -1)), Quantity("psi", "rad")),
    controls=(Quantity("acc", "m/s^2", (1, -2)), Quantity("turn", "rad/s", (0, -1))),
    position=("x", "y"),
    params={"vmin": 5.0, "vmax": 10.0, "amax": 2.0, "turn_max": 0.5},
    dynamics=_ac_dynamics, bounds=_ac_bounds, from_path=_ac_from_path,
    speed=lambda p: p["vmax"],
))


# --- 3-D point-mass aircraft (the paper's Section V-A model) -----------------------------------

def _pm_drag(V: Any, n: Any, p: dict[str, float]) -> Any:
    """Parabolic polar ``C_D = C_D0 + K C_L²`` with ``C_L = 2 n m g / (ρ V² S)``."""
    q_s = 0.5 * p["rho"] * p["S"] * V ** 2
    weight = p["mass"] * p["g"]
    return q_s * p["CD0"] + p["K"] * (n * weight) ** 2 / q_s


def _pm_dynamics(x: Any, u: Any, p: dict[str, float]) -> list[Any]:
    V, gam, chi = x[3], x[4], x[5]
    thrust, n, mu = u[0], u[1], u[2]
    g = p["g"]
    return [
        V * mg.cos(gam) * mg.cos(chi),
        V * mg.cos(gam) * mg.sin(chi),
        V * mg.sin(gam),
        (thrust - _pm_drag(V, n, p)) / p["mass"] - g * mg.sin(gam),
        (g / V) * (n * mg.cos(mu) - mg.cos(gam)),
        g * n * mg.sin(mu) / (V * mg.cos(gam)),
    ]


def _pm_effort(u: Any, p: dict[str, float]) -> Any:
    """Order-one control effort: thrust fraction, load factor away from 1, bank angle."""
    return (u[0] / p["thrust_max"]) ** 2 + (u[1] - 1.0) ** 2 + (u[2] / p["mu_max"]) ** 2


def _pm_bounds(p: dict[str, float]) -> Bounds:
    return {"V": (p["vmin"], p["vmax"]), "gamma": (-p["gamma_max"], p["gamma_max"]),
            "thrust": (p["thrust_min"], p["thrust_max"]), "n": (p["n_min"], p["n_max"]),
            "mu": (-p["mu_max"], p["mu_max"])}


def _pm_from_path(t: np.ndarray, r: np.ndarray, p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    v, a = _derivatives(t, r)
    speed = np.clip(np.linalg.norm(v, axis=0), p["vmin"], p["vmax"])
    gam = np.arcsin(np.clip(v[2] / speed, -1.0, 1.0))
    chi = np.unwrap(np.arctan2(v[1], v[0]))
    n = np.ones_like(t)
    thrust = np.clip(_pm_drag(speed, n, p) + p["mass"] * (np.gradient(speed, t) + p["g"] * np.sin(gam)),
                     p["thrust_min"], p["thrust_max"])
    mu = np.arctan2(speed * np.gradient(chi, t) * np.cos(gam), p["g"])
    return np.vstack([r, speed, gam, chi]), np.vstack([thrust, n / np.cos(mu), mu])


POINT_MASS_3D = register_model(VehicleModel(
    name="point_mass_3d",
    description=("point-mass aircraft (x, y, h, V, gamma, chi; thrust, load factor, bank angle) "
                 "with a parabolic drag polar; defaults: a generic medium jet of the A320 class"),
    states=(Quantity("x", "m", (1, 0)), Quantity("y", "m", (1, 0)), Quantity("h", "m", (1, 0)),
            Quantity("V", "m/s", (1, -1)), Quantity("gamma", "rad"), Quantity("chi", "rad")),
    controls=(Quantity("thrust", "N", ref=1.0e5), Quantity("n", "1"), Quantity("mu", "rad")),
    position=("x", "y", "h"),
    # Generic medium jet (A320 class): mass, wing area and thrust from public Airbus A320 data
    # (S = 122.6 m², two CFM56-class engines); drag polar of the order of Eurocontrol BADA 3's
    # A320 cruise coefficients (CD0 ≈ 0.024, CD2 ≈ 0.0375); ISA density at 10 km.
    params={"mass": 65000.0, "S": 122.6, "CD0": 0.024, "K": 0.0375, "rho": 0.4135, "g": 9.80665,
            "vmin": 150.0, "vmax": 240.0, "gamma_max": 0.1, "thrust_min": 0.0,
            "thrust_max": 1.2e5, "n_min": 0.5, "n_max": 1.5, "mu_max": 0.5236},
    dynamics=_pm_dynamics, bounds=_pm_bounds, from_path=_pm_from_path, effort=_pm_effort,
    speed=lambda p: 0.5 * (p["vmin"] + p["vmax"]),
))
