"""Scenario families generated in code: rings of vehicles swapping sides, seeded random encounters
and seeded crossing traffic over a square.

Each generator returns the raw scenario mapping of the bundled files' schema (``README.md`` here)
with its ``name`` set, so that it goes through the same validation, pipeline and checks as a file;
``build(kind, **params)`` returns it parsed, and ``GENERATORS`` maps the kinds a sweep names
(``"ring"``, ``"random"``, ``"crossing"``) to the generators.
"""
from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

from modelgen.errors import ScenarioError
from modelgen.trajectory.scenario import Scenario, parse

SEPARATION = 10.0  # m
VMAX, AMAX = 10.0, 3.0  # m/s, m/s^2: the planar aircraft of the Table I scenarios

# Crossing traffic: the square's side and the start-time window grow with sqrt(n), so that the
# number of vehicles per unit area, and per unit area at any one time, stays about constant.
SIDE_PER_ROOT = 60.0  # m: the side of the square is SIDE_PER_ROOT * sqrt(n)
WINDOW_PER_ROOT = 5.0  # s: start times are uniform over [0, WINDOW_PER_ROOT * sqrt(n)]
ENTRY_SPEED_FRACTION = 0.8  # start speed, as a fraction of VMAX, along the heading to the goal
# Two times are close when they differ by less than the time to fly CLOSE_SEPARATIONS at entry speed.
CLOSE_SEPARATIONS = 4.0
START_SPACING = 4.0  # separations between the start points of vehicles whose start times are close
GOAL_SPACING = 3.0  # separations between the goals of vehicles whose earliest arrivals are close
MIN_ROUTE_FRACTION = 0.5  # a route is at least this fraction of the square's side long
DRAW_BATCH, DRAW_BATCHES = 64, 200  # candidate points per draw, and draws before giving up

# Corners of the square [-1, 1]², counter-clockwise from south-west, and the direction along the side
# that starts at each: side 0 is south, 1 east, 2 north, 3 west.
CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
DIRECTIONS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def _vehicle(name: str, start: np.ndarray, goal: np.ndarray, speed: float) -> dict[str, Any]:
    heading = (goal - start) / np.linalg.norm(goal - start)
    distance = float(np.linalg.norm(goal - start))
    return {
        "name": name, "model": "planar", "params": {"vmax": VMAX, "amax": AMAX},
        "start": {"x": float(start[0]), "y": float(start[1]), "vx": float(speed * heading[0]), "vy": float(speed * heading[1])},
        "goal": {"x": float(goal[0]), "y": float(goal[1])},
        "duration": [1.0, float(6 * distance / VMAX + 30)],
    }


def _scenario(name: str, description: str, vehicles: list[dict[str, Any]], eval_points: int, elements: int,
              nodes: int, initial: str) -> dict[str, Any]:
    return {
        "name": name,
        "description": description,
        "scaling": {"length": SEPARATION, "time": 1.0},
        "discretisation": {"elements": elements, "nodes": nodes, "eval_points": eval_points},
        "separation": {"shape": "disk", "distance": SEPARATION},
        "initial": {"method": initial},
        "vehicles": vehicles,
    }


def ring(n: int, eval_points: int = 7, initial: str = "straight", *, elements: int = 2,
         nodes: int = 5) -> dict[str, Any]:
    """``n`` vehicles evenly spaced on a circle, each flying to the opposite point at full speed.

    The radius grows with ``n`` so that neighbours start 2.5 separations apart; a small rotation of
    the goals breaks the symmetry that would make every straight line meet at the centre at once.
    """
    radius = max(60.0, 2.5 * SEPARATION * n / (2 * np.pi))
    angles = 2 * np.pi * np.arange(n) / n
    vehicles = []
    for i, a in enumerate(angles):
        start = radius * np.array([np.cos(a), np.sin(a)])
        goal = radius * np.array([np.cos(a + np.pi + 0.05), np.sin(a + np.pi + 0.05)])
        vehicles.append(_vehicle(f"a{i + 1}", start, goal, VMAX))
    return _scenario(f"ring_{n}", f"ring of {n} vehicles swapping sides", vehicles, eval_points, elements,
                     nodes, initial)


def random_encounter(seed: int, initial: str = "straight", *, eval_points: int = 7, elements: int = 2,
                     nodes: int = 5) -> dict[str, Any]:
    """2-5 vehicles from random points of a 100 m circle to roughly opposite points (seeded)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 6))
    while True:
        angles = rng.uniform(0, 2 * np.pi, n)
        starts = 100.0 * np.column_stack([np.cos(angles), np.sin(angles)])
        away = angles + np.pi + rng.uniform(-0.6, 0.6, n)
        goals = rng.uniform(60.0, 120.0, (n, 1)) * np.column_stack([np.cos(away), np.sin(away)])
        if _spread(starts) > 3 * SEPARATION and _spread(goals) > 3 * SEPARATION:
            break
    speeds = rng.uniform(0.3, 1.0, n) * VMAX
    vehicles = [_vehicle(f"a{i + 1}", starts[i], goals[i], speeds[i]) for i in range(n)]
    return _scenario(f"random_{seed}", f"random encounter {seed}: {n} vehicles", vehicles, eval_points,
                     elements, nodes, initial)


def _spread(points: np.ndarray) -> float:
    """The smallest distance between two of ``points`` (infinite for fewer than two)."""
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return float(d[np.triu_indices(len(points), 1)].min()) if len(points) > 1 else np.inf


def crossing_side(n: int, side_per_root: float = SIDE_PER_ROOT) -> float:
    """The side (m) of the square that ``crossing`` puts ``n`` vehicles in."""
    return side_per_root * float(np.sqrt(n))


def crossing(n: int, seed: int, *, side_per_root: float = SIDE_PER_ROOT,
             window_per_root: float = WINDOW_PER_ROOT, elements: int = 2, nodes: int = 5,
             eval_points: int = 7, initial: str = "straight") -> dict[str, Any]:
    """``n`` vehicles crossing a square centred on the origin, from its sides to other sides (seeded).

    Start times are uniform over ``[0, window_per_root·√n]``; each vehicle enters at a random point
    of a random side, at 0.8·vmax towards a random point of another side at least half the side
    away. Points are re-drawn until vehicles with close start times start ``START_SPACING``
    separations apart and vehicles with close earliest arrivals (start time + distance / vmax) end
    ``GOAL_SPACING`` separations apart, so that no instance is infeasible from the outset. Vehicles
    are named ``a1, a2, ...`` in order of start time.
    """
    if n < 1:
        raise ValueError(f"crossing traffic needs at least one vehicle, got n = {n}")
    rng = np.random.default_rng(seed)
    side, window = crossing_side(n, side_per_root), window_per_root * float(np.sqrt(n))
    half, speed = side / 2, ENTRY_SPEED_FRACTION * VMAX
    close_time = CLOSE_SEPARATIONS * SEPARATION / speed
    start_times = np.sort(rng.uniform(0.0, window, n))
    starts, goals, arrivals = np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
    for k, start_time in enumerate(start_times):
        neighbours = starts[:k][np.abs(start_times[:k] - start_time) < close_time]
        entry, starts[k] = _draw(rng, half, lambda count: rng.integers(0, 4, count),
                                 lambda candidates: _clear_of(candidates, neighbours, START_SPACING * SEPARATION))
        _, goals[k] = _draw(rng, half, lambda count: (entry + rng.integers(1, 4, count)) % 4,
                            lambda candidates: _goal_allowed(candidates, starts[k], start_time, goals[:k],
                                                             arrivals[:k], close_time, MIN_ROUTE_FRACTION * side))
        arrivals[k] = start_time + np.linalg.norm(goals[k] - starts[k]) / VMAX
    vehicles = [_vehicle(f"a{i + 1}", starts[i], goals[i], speed) | {"start_time": float(start_times[i])}
                for i in range(n)]
    description = f"crossing traffic {seed}: {n} vehicles over a {side:.0f} m square, starting within {window:.0f} s"
    return _scenario(f"crossing_{n}_s{seed}", description, vehicles, eval_points, elements, nodes, initial)


def _goal_allowed(candidates: np.ndarray, start: np.ndarray, start_time: float, goals: np.ndarray,
                  arrivals: np.ndarray, close_time: float, min_route: float) -> np.ndarray:
    """Mask of candidate goals at least ``min_route`` from the start and ``GOAL_SPACING``
    separations from the goals of earlier vehicles whose earliest arrivals are close to theirs."""
    route = np.linalg.norm(candidates - start, axis=1)
    close = np.abs(start_time + route[:, None] / VMAX - arrivals[None]) < close_time
    apart = np.linalg.norm(candidates[:, None] - goals[None], axis=-1) >= GOAL_SPACING * SEPARATION
    return (route >= min_route) & (apart | ~close).all(axis=1)


def _clear_of(points: np.ndarray, others: np.ndarray, distance: float) -> np.ndarray:
    """Mask of ``points`` at least ``distance`` from every one of ``others``."""
    return (np.linalg.norm(points[:, None] - others[None], axis=-1) >= distance).all(axis=1)


def _draw(rng: np.random.Generator, half: float, sides: Callable[[int], np.ndarray],
          allowed: Callable[[np.ndarray], np.ndarray]) -> tuple[int, np.ndarray]:
    """The first allowed point of batches of uniform points on the square's ``sides``, and its side.

    ``sides(count)`` draws the side of each candidate; candidates come in batches so that
    ``allowed`` tests them with array operations.
    """
    for _ in range(DRAW_BATCHES):
        side = sides(DRAW_BATCH)
        points = half * (CORNERS[side] + 2 * rng.uniform(0.0, 1.0, (DRAW_BATCH, 1)) * DIRECTIONS[side])
        ok = allowed(points)
        if ok.any():
            first = int(np.argmax(ok))
            return int(side[first]), points[first]
    raise ValueError(f"no point of the {2 * half:.0f} m square keeps the crossing traffic's spacing after "
                     f"{DRAW_BATCH * DRAW_BATCHES} draws: the square is too small for its traffic")


GENERATORS: dict[str, Callable[..., dict[str, Any]]] = {
    "ring": ring, "random": random_encounter, "crossing": crossing,
}


def generate(kind: str, **params: Any) -> dict[str, Any]:
    """The raw scenario mapping of generator ``kind`` (a key of ``GENERATORS``) with ``params``."""
    if kind not in GENERATORS:
        raise ScenarioError(f"unknown scenario generator {kind!r}; known: {', '.join(sorted(GENERATORS))}")
    generator = GENERATORS[kind]
    try:
        inspect.signature(generator).bind(**params)
    except TypeError as exc:
        raise ScenarioError(f"scenario generator {kind!r}: {exc}") from None
    return generator(**params)


def build(kind: str, **params: Any) -> Scenario:
    """The validated scenario of generator ``kind`` with ``params``, ready for the pipeline."""
    raw = generate(kind, **params)
    source = f"{kind}({', '.join(f'{key}={value!r}' for key, value in params.items())})"
    return parse(raw, source, raw["name"])
