"""What the figures and the animation share: the vehicles' colours, the colour that means "too
close", matplotlib, the scene's length unit and the obstacles' footprints.

Red means too close (a pair below the separation, the exclusion region), so no vehicle is red:
matplotlib's default cycle with its red swapped for an indigo up to ten vehicles, else hues a golden
angle apart that leave out the reds.
"""
from __future__ import annotations

import colorsys
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import PlotsUnavailable
from modelgen.trajectory.scenario import ObstacleSpec, Scenario
from modelgen.trajectory.solution import Trajectory

TOO_CLOSE = "#e00000"
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#393b79", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
HUES = (35.0, 325.0)  # degrees: the hues of the generated colours, clear of red on both sides
GOLDEN = 0.381966  # a golden angle, as a fraction of the circle: consecutive vehicles get distant hues
LIGHTNESS, SATURATION = 0.42, 0.7
INSTALL_HINT = "matplotlib is needed for the figures: pip install 'modelgen[plots]' (bash setup.sh installs it)"


def vehicle_colours(count: int) -> list[str]:
    """``count`` colours, one per vehicle in order, as ``#rrggbb``; none of them red."""
    if count <= len(CYCLE):
        return list(CYCLE[:count])
    low, high = HUES
    hues = (low + (index * GOLDEN) % 1.0 * (high - low) for index in range(count))
    rgb = (colorsys.hls_to_rgb(hue / 360.0, LIGHTNESS, SATURATION) for hue in hues)
    return ["#" + "".join(f"{round(255 * channel):02x}" for channel in colour) for colour in rgb]


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (no display needed), or an error that says how to install it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotsUnavailable(INSTALL_HINT) from exc
    return plt


def save_figure(plt: Any, fig: Any, path: Path) -> Path:
    """Write ``fig`` as PNG at the figures' resolution and free it."""
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def scene_unit(scenario: Scenario, trajs: list[Trajectory]) -> tuple[float, str]:
    """The length unit of a scene's axes: km when it is larger than 20 km, else m (metres per unit, name)."""
    extent = max(np.ptp(tr.X[tr.axis_rows(("x", "y"))], axis=1).max() for tr in trajs)
    return (1000.0, "km") if extent > 20_000 else (1.0, "m")


def obstacle_patch(obs: ObstacleSpec, k: float, plt: Any) -> Any:
    """The obstacle's footprint at t = 0 (a moving one also gets its centre's track, drawn separately)."""
    xy = [obs.axes.index("x"), obs.axes.index("y")]
    centre = obs.center[xy] / k
    label = obs.name + (f"  (t ∈ [{obs.time[0]:g}, {obs.time[1]:g}] s)" if obs.time else "  (permanent)")
    style = dict(alpha=0.35 if obs.time is None else 0.2, hatch=None if obs.time is None else "//",
                 facecolor="grey", edgecolor="k", label=label)
    if obs.shape == "box":
        half = obs.size[xy] / k
        return plt.Rectangle(centre - half, *(2 * half), **style)
    if obs.shape in ("disk", "ball"):
        return plt.Circle(centre, obs.size[0] / k, **style)
    return plt.Polygon((obs.size - obs.center)[:, xy] / k + centre, closed=True, **style)
