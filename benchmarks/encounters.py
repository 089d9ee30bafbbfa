"""Scenario families shared by the benchmarks: rings of vehicles swapping sides, seeded random
encounters, and a way to run ``modelgen solve`` on them and read its ``results.json``.

Scenarios are written as JSON files in the bundled TOML schema (``modelgen/scenarios/README.md``),
so every benchmark goes through the same validation, pipeline and checks as a user's file.
"""
from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.cli import main

SEPARATION = 10.0  # m
VMAX, AMAX = 10.0, 3.0  # m/s, m/s^2: the planar aircraft of the Table I scenarios


def _vehicle(name: str, start: np.ndarray, goal: np.ndarray, speed: float) -> dict[str, Any]:
    heading = (goal - start) / np.linalg.norm(goal - start)
    distance = float(np.linalg.norm(goal - start))
    return {
        "name": name, "model": "planar", "params": {"vmax": VMAX, "amax": AMAX},
        "start": {"x": float(start[0]), "y": float(start[1]), "vx": float(speed * heading[0]), "vy": float(speed * heading[1])},
        "goal": {"x": float(goal[0]), "y": float(goal[1])},
        "duration": [1.0, float(6 * distance / VMAX + 30)],
    }


def _scenario(description: str, vehicles: list[dict[str, Any]], eval_points: int, elements: int = 2,
              nodes: int = 5, initial: str = "straight") -> dict[str, Any]:
    return {
        "description": description,
        "scaling": {"length": SEPARATION, "time": 1.0},
        "discretisation": {"elements": elements, "nodes": nodes, "eval_points": eval_points},
        "separation": {"shape": "disk", "distance": SEPARATION},
        "initial": {"method": initial},
        "vehicles": vehicles,
    }


def ring(n: int, eval_points: int = 7, initial: str = "straight") -> dict[str, Any]:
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
    return _scenario(f"ring of {n} vehicles swapping sides", vehicles, eval_points, initial=initial)


def random_encounter(seed: int, initial: str = "straight") -> dict[str, Any]:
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
    return _scenario(f"random encounter {seed}: {n} vehicles", vehicles, 7, initial=initial)


def _spread(points: np.ndarray) -> float:
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return float(d[np.triu_indices(len(points), 1)].min()) if len(points) > 1 else np.inf


def write(raw: dict[str, Any], path: Path) -> Path:
    """Write a scenario file (JSON) and return its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(raw, indent=1))
    return path


def solve(scenario: str | Path, out: Path, *extra: str, quiet: bool = True) -> dict[str, Any]:
    """``modelgen solve SCENARIO --out OUT --no-plots EXTRA...``; returns its results.json."""
    argv = ["solve", str(scenario), "--out", str(out), "--no-plots", *extra]
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink) if quiet else contextlib.nullcontext():
        main(argv)
    results = out / "results.json"
    if not results.exists():
        return {"status": "error", "message": sink.getvalue()[-2000:]}
    return json.loads(results.read_text())
