"""Scenario files: the schema, validation that names the bad field, and loading.

A scenario is a TOML (or JSON) file; the bundled ones live in ``modelgen/scenarios/`` and are
addressed by their file's stem (``table1_case1``). The schema is documented in
``modelgen/scenarios/README.md``. Values are in user units (metres, seconds, radians).
"""
from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import ScenarioError
from modelgen.trajectory.nodes import NODE_FAMILIES
from modelgen.trajectory.vehicles import MODELS, VehicleModel

OBSTACLE_SHAPES = ("box", "disk", "ball", "polygon")
ZONE_SHAPES = ("disk", "box")
INITIAL_METHODS = ("straight", "potential")
EVAL_STATES = ("explicit", "substitute")
AVOIDANCE_MODES = ("rounds", "all")


NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class VehicleSpec:
    name: str
    model: VehicleModel
    params: dict[str, float]
    start: dict[str, float]
    goal: dict[str, float]
    start_time: float
    duration: tuple[float, float]
    weight: float


@dataclass(frozen=True)
class ObstacleSpec:
    """A 4-D obstacle: a convex shape over ``axes`` (position names), optionally moving, over ``time``."""

    name: str
    shape: str
    axes: tuple[str, ...]
    center: np.ndarray
    size: np.ndarray
    time: tuple[float, float] | None
    velocity: np.ndarray


@dataclass(frozen=True)
class SeparationSpec:
    shape: str
    distance: float
    axes: tuple[str, ...]
    prune: bool
    dual_time_bound: float


@dataclass(frozen=True)
class Discretisation:
    elements: int
    nodes: int
    eval_points: int
    family: str
    eval_states: str = "explicit"


@dataclass(frozen=True)
class AvoidanceSpec:
    """How the pairwise avoidance enters the NLP: all interval pairs (the paper's), or in rounds.

    ``initial_margin`` picks the first round's interval pairs from the initial guess, ``margin``
    those each solution brings near (separations): a guess is further from the answer than a solution.
    """

    mode: str = "rounds"
    initial_margin: float = 2.0
    margin: float = 1.3
    max_rounds: int = 12


@dataclass(frozen=True)
class RefinementSpec:
    """Evaluation points added where the flown polynomials come closer than ``threshold`` separations."""

    enabled: bool = True
    threshold: float = 0.99
    max_passes: int = 8


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    length: float
    time: float
    discretisation: Discretisation
    vehicles: tuple[VehicleSpec, ...]
    obstacles: tuple[ObstacleSpec, ...]
    separation: SeparationSpec | None
    initial: str
    effort: float
    solver: str | None
    solver_options: dict[str, Any] = field(default_factory=dict)
    avoidance: AvoidanceSpec = AvoidanceSpec()
    refinement: RefinementSpec = RefinementSpec()


def bundled_names() -> list[str]:
    """Stems of the scenario files shipped with the package."""
    folder = resources.files("modelgen.scenarios")
    return sorted(Path(p.name).stem for p in folder.iterdir() if p.name.endswith((".toml", ".json")))


def resolve(name_or_path: str) -> Path:
    """A bundled scenario's stem, or a path to a scenario file."""
    path = Path(name_or_path)
    if path.suffix in (".toml", ".json") and path.exists():
        return path
    for suffix in (".toml", ".json"):
        bundled = resources.files("modelgen.scenarios") / f"{name_or_path}{suffix}"
        if bundled.is_file():
            return Path(str(bundled))
    raise ScenarioError(f"no scenario {name_or_path!r}: not a file, and not one of the bundled "
                        f"scenarios ({', '.join(bundled_names())})")


def load(name_or_path: str) -> Scenario:
    """Read, validate and return a scenario."""
    path = resolve(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
        raw = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from exc
    return parse(raw, str(path), path.stem)


class _Reader:
    """Typed access to a nested dict that reports ``file: dotted.path: problem`` on any error."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, problem: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {where}: {problem}")

    def table(self, raw: dict, key: str, where: str, required: bool = False, needs: str = "") -> dict:
        """``raw[key]`` as a table; ``needs`` says what it holds, for the error when it is not one."""
        value = raw.get(key, None if required else {})
        if not isinstance(value, dict):
            problem = "missing table" if value is None else "must be a table"
            raise self.fail(_join(where, key), f"{problem}: {needs}" if needs else problem)
        return value

    def number(self, raw: dict, key: str, where: str, default: float | None = None,
               positive: bool = False) -> float:
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(_join(where, key), "missing number" if value is None else f"must be a number, got {value!r}")
        if positive and not value > 0:
            raise self.fail(_join(where, key), f"must be positive, got {value!r}")
        return float(value)

    def integer(self, raw: dict, key: str, where: str, default: int, minimum: int) -> int:
        value = raw.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(_join(where, key), f"must be an integer ≥ {minimum}, got {value!r}")
        return value

    def choice(self, raw: dict, key: str, where: str, options: tuple[str, ...], default: str | None) -> str:
        value = raw.get(key, default)
        if value not in options:
            raise self.fail(_join(where, key), f"must be one of {', '.join(options)}, got {value!r}")
        return value

    def vector(self, raw: dict, key: str, where: str, length: int | None = None,
               default: list | None = None) -> np.ndarray:
        value = raw.get(key, default)
        ok = isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok or (length is not None and len(value) != length):
            want = f"{length} numbers" if length is not None else "a list of numbers"
            raise self.fail(_join(where, key), f"must be {want}, got {value!r}")
        return np.asarray(value, dtype=float)

    def name(self, raw: dict, where: str, default: str) -> str:
        value = raw.get("name", default)
        if not isinstance(value, str) or not NAME.match(value):
            raise self.fail(_join(where, "name"), f"must be letters, digits and '_' (it names model variables), got {value!r}")
        return value

    def unknown(self, raw: dict, allowed: set[str], where: str) -> None:
        extra = sorted(set(raw) - allowed)
        if extra:
            raise self.fail(_join(where, extra[0]), f"unknown field (allowed: {', '.join(sorted(allowed))})")


def _join(where: str, key: Any) -> str:
    return f"{where}.{key}" if where else str(key)


def parse(raw: dict, source: str, stem: str) -> Scenario:
    """Validate a scenario's raw mapping; every error names ``source`` and the offending field."""
    r = _Reader(source)
    r.unknown(raw, {"name", "description", "scaling", "discretisation", "vehicles", "obstacles",
                    "separation", "initial", "objective", "solver", "avoidance", "refinement"}, "")
    scaling = r.table(raw, "scaling", "")
    r.unknown(scaling, {"length", "time"}, "scaling")
    vehicles_raw = raw.get("vehicles")
    if not isinstance(vehicles_raw, list) or not vehicles_raw:
        raise r.fail("vehicles", "must be a non-empty array of tables ([[vehicles]])")
    vehicles = tuple(_vehicle(r, v, f"vehicles[{i}]", i) for i, v in enumerate(vehicles_raw))
    names = [v.name for v in vehicles]
    if len(set(names)) != len(names):
        raise r.fail("vehicles", f"vehicle names must be unique, got {names}")
    positions = set.intersection(*(set(v.model.position) for v in vehicles))
    obstacles_raw = raw.get("obstacles", [])
    if not isinstance(obstacles_raw, list):
        raise r.fail("obstacles", "must be an array of tables ([[obstacles]])")
    obstacles = tuple(_obstacle(r, o, f"obstacles[{i}]", positions, i) for i, o in enumerate(obstacles_raw))
    separation = _separation(r, raw, positions) if "separation" in raw else None
    if separation is None and len(vehicles) > 1:
        raise r.fail("separation", "missing table: several vehicles need a separation zone")
    initial = r.table(raw, "initial", "")
    r.unknown(initial, {"method"}, "initial")
    objective = r.table(raw, "objective", "")
    r.unknown(objective, {"effort"}, "objective")
    solver = r.table(raw, "solver", "")
    r.unknown(solver, {"name", "options"}, "solver")
    options = r.table(solver, "options", "solver")
    name = solver.get("name")
    if name is not None and not isinstance(name, str):
        raise r.fail("solver.name", f"must be a string, got {name!r}")
    desc = raw.get("description", "")
    if not isinstance(desc, str):
        raise r.fail("description", "must be a string")
    return Scenario(
        name=r.name(raw, "", re.sub(r"\W", "_", stem)), description=desc, source=source,
        length=r.number(scaling, "length", "scaling", 1.0, positive=True),
        time=r.number(scaling, "time", "scaling", 1.0, positive=True),
        discretisation=_discretisation(r, r.table(raw, "discretisation", "")),
        vehicles=vehicles, obstacles=obstacles, separation=separation,
        initial=r.choice(initial, "method", "initial", INITIAL_METHODS, "straight"),
        effort=r.number(objective, "effort", "objective", 0.0),
        solver=name, solver_options=dict(options),
        avoidance=_avoidance(r, r.table(raw, "avoidance", "")),
        refinement=_refinement(r, r.table(raw, "refinement", "")),
    )


def _avoidance(r: _Reader, raw: dict) -> AvoidanceSpec:
    w, default = "avoidance", AvoidanceSpec()
    r.unknown(raw, {"mode", "initial_margin", "margin", "max_rounds"}, w)
    return AvoidanceSpec(mode=r.choice(raw, "mode", w, AVOIDANCE_MODES, default.mode),
                         initial_margin=r.number(raw, "initial_margin", w, default.initial_margin, positive=True),
                         margin=r.number(raw, "margin", w, default.margin, positive=True),
                         max_rounds=r.integer(raw, "max_rounds", w, default.max_rounds, 1))


def _refinement(r: _Reader, raw: dict) -> RefinementSpec:
    w, default = "refinement", RefinementSpec()
    r.unknown(raw, {"enabled", "threshold", "max_passes"}, w)
    enabled = raw.get("enabled", default.enabled)
    if not isinstance(enabled, bool):
        raise r.fail(f"{w}.enabled", f"must be true or false, got {enabled!r}")
    return RefinementSpec(enabled=enabled, threshold=r.number(raw, "threshold", w, default.threshold, positive=True),
                          max_passes=r.integer(raw, "max_passes", w, default.max_passes, 0))


def _discretisation(r: _Reader, raw: dict) -> Discretisation:
    w = "discretisation"
    r.unknown(raw, {"elements", "nodes", "eval_points", "family", "eval_states"}, w)
    return Discretisation(
        elements=r.integer(raw, "elements", w, 2, 1), nodes=r.integer(raw, "nodes", w, 5, 2),
        eval_points=r.integer(raw, "eval_points", w, 7, 2),
        family=r.choice(raw, "family", w, NODE_FAMILIES, "cgl"),
        eval_states=r.choice(raw, "eval_states", w, EVAL_STATES, Discretisation.eval_states),
    )


def _vehicle(r: _Reader, raw: Any, w: str, index: int) -> VehicleSpec:
    if not isinstance(raw, dict):
        raise r.fail(w, "must be a table")
    r.unknown(raw, {"name", "model", "params", "start", "goal", "start_time", "duration", "weight"}, w)
    model_name = raw.get("model")
    if model_name not in MODELS:
        raise r.fail(f"{w}.model", f"unknown vehicle model {model_name!r}; known: {', '.join(sorted(MODELS))}")
    model = MODELS[model_name]
    params = r.table(raw, "params", w)
    for key in params:
        if key not in model.params:
            raise r.fail(f"{w}.params.{key}", f"unknown parameter of model {model.name!r} "
                         f"(known: {', '.join(sorted(model.params))})")
        r.number(params, key, f"{w}.params")
    states = set(model.state_names)
    position = ", ".join(f"{key} = ..." for key in model.position)
    start, goal = (r.table(raw, label, w, required=True, needs=(
        f"the {label} state of a {model.name!r} vehicle, at least its position, e.g. {label} = {{{position}}} "
        f"(states: {', '.join(model.state_names)})")) for label in ("start", "goal"))
    for label, table in (("start", start), ("goal", goal)):
        for key in table:
            if key not in states:
                raise r.fail(f"{w}.{label}.{key}", f"unknown state of model {model.name!r} "
                             f"(states: {', '.join(model.state_names)})")
            r.number(table, key, f"{w}.{label}")
    for key in model.position:
        if key not in start or key not in goal:
            raise r.fail(f"{w}.{'start' if key not in start else 'goal'}.{key}", "position must be given")
    duration = r.vector(raw, "duration", w, 2)
    if not 0 < duration[0] < duration[1]:
        raise r.fail(f"{w}.duration", f"must be [lo, hi] with 0 < lo < hi, got {duration.tolist()}")
    return VehicleSpec(
        name=r.name(raw, w, f"a{index + 1}"), model=model,
        params=model.merged_params({k: float(v) for k, v in params.items()}),
        start={k: float(v) for k, v in start.items()}, goal={k: float(v) for k, v in goal.items()},
        start_time=r.number(raw, "start_time", w, 0.0), duration=(float(duration[0]), float(duration[1])),
        weight=r.number(raw, "weight", w, 1.0, positive=True),
    )


def _axes(r: _Reader, raw: dict, w: str, positions: set[str], default: list[str]) -> tuple[str, ...]:
    axes = raw.get("axes", default)
    if not isinstance(axes, list) or not axes or any(a not in positions for a in axes) or len(set(axes)) != len(axes):
        raise r.fail(f"{w}.axes", f"must be distinct position names shared by all vehicles "
                     f"({', '.join(sorted(positions))}), got {axes!r}")
    return tuple(axes)


def _obstacle(r: _Reader, raw: Any, w: str, positions: set[str], index: int) -> ObstacleSpec:
    if not isinstance(raw, dict):
        raise r.fail(w, "must be a table")
    r.unknown(raw, {"name", "shape", "axes", "center", "half_widths", "radius", "vertices", "time",
                    "velocity"}, w)
    shape = r.choice(raw, "shape", w, OBSTACLE_SHAPES, None)
    axes = _axes(r, raw, w, positions, ["x", "y"])
    dim = len(axes)
    center = r.vector(raw, "center", w, dim)
    if shape == "box":
        size = r.vector(raw, "half_widths", w, dim)
        if np.any(size <= 0):
            raise r.fail(f"{w}.half_widths", "must be positive")
    elif shape in ("disk", "ball"):
        if shape == "disk" and dim != 2:
            raise r.fail(f"{w}.axes", "a disk needs two axes (use a ball for three)")
        size = np.array([r.number(raw, "radius", w, positive=True)])
    else:
        if dim != 2:
            raise r.fail(f"{w}.axes", "a polygon needs two axes")
        verts = raw.get("vertices")
        if not isinstance(verts, list) or len(verts) < 3:
            raise r.fail(f"{w}.vertices", "must be a list of at least three [x, y] points")
        size = np.array([r.vector({"v": v}, "v", f"{w}.vertices[{i}]", 2) for i, v in enumerate(verts)])
    window = None
    if "time" in raw:
        t = r.vector(raw, "time", w, 2)
        if not t[0] < t[1]:
            raise r.fail(f"{w}.time", f"must be [start, end] with start < end, got {t.tolist()}")
        window = (float(t[0]), float(t[1]))
    return ObstacleSpec(
        name=r.name(raw, w, f"o{index + 1}"), shape=shape, axes=axes, center=center, size=size, time=window,
        velocity=r.vector(raw, "velocity", w, dim, default=[0.0] * dim),
    )


def _separation(r: _Reader, raw: dict, positions: set[str]) -> SeparationSpec:
    w = "separation"
    sep = r.table(raw, w, "")
    r.unknown(sep, {"shape", "distance", "axes", "prune", "dual_time_bound"}, w)
    prune = sep.get("prune", False)
    if not isinstance(prune, bool):
        raise r.fail(f"{w}.prune", f"must be true or false, got {prune!r}")
    return SeparationSpec(
        shape=r.choice(sep, "shape", w, ZONE_SHAPES, "disk"),
        distance=r.number(sep, "distance", w, positive=True),
        axes=_axes(r, sep, w, positions, sorted(positions & {"x", "y"})),
        prune=prune, dual_time_bound=r.number(sep, "dual_time_bound", w, 0.0),
    )
