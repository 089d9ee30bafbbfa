"""The figures of scenarios.md, written as PNG files (matplotlib is an optional extra).

- ``trajectories.png``: X–Y paths with evaluation points, obstacles (a moving one at t = 0 with an
  arrow along its centre's track), and the separation zones at each pair's closest approach
  (Fig. 3a, 4a/c/e);
- ``relative_motion.png``: ``r(b) − r(a)`` of every pair (the 12 closest when there are more) on a
  fine common time grid with the exclusion region, which must not be entered (Fig. 4b/d/f);
- ``x_time.png``: x against time with each timed obstacle's space–time region (Fig. 3b).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import PlotsUnavailable
from modelgen.trajectory.checks import obstacle_shape
from modelgen.trajectory.polar import Ball
from modelgen.trajectory.scenario import ObstacleSpec, Scenario
from modelgen.trajectory.solution import Trajectory

RELATIVE_MOTION_PAIRS = 12  # most panels of the relative-motion figure (the closest pairs when there are more)
INSTALL_HINT = "matplotlib is needed for the figures: pip install 'modelgen[plots]' (bash setup.sh installs it)"


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotsUnavailable(INSTALL_HINT) from exc
    return plt


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _unit(scenario: Scenario, trajs: list[Trajectory]) -> tuple[float, str]:
    """Plot in km when the scene is larger than 20 km."""
    extent = max(np.ptp(tr.X[tr.axis_rows(("x", "y"))], axis=1).max() for tr in trajs)
    return (1000.0, "km") if extent > 20_000 else (1.0, "m")


def _obstacle_patch(obs: ObstacleSpec, k: float, plt: Any) -> Any:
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


def plot_trajectories(scenario: Scenario, trajs: list[Trajectory], path: Path,
                      closest: dict[str, dict[str, float]] | None = None) -> Path:
    """X–Y projection: polynomial paths, straight segments, evaluation points, obstacles, zones."""
    plt = _pyplot()
    k, unit = _unit(scenario, trajs)
    fig, ax = plt.subplots(figsize=(7, 6))
    horizon = (min(tr.t0 for tr in trajs), max(tr.tf for tr in trajs))
    for obs in scenario.obstacles:
        if {"x", "y"} <= set(obs.axes):
            ax.add_patch(_obstacle_patch(obs, k, plt))
            if np.any(obs.velocity != 0):
                t = np.array(obs.time or horizon)
                xy = [obs.axes.index("x"), obs.axes.index("y")]
                track = (obs.center[xy, None] + obs.velocity[xy, None] * t) / k
                ax.plot(*track, ls="--", color="grey", lw=0.8)
                ax.annotate("", xy=track[:, 1], xytext=track.mean(axis=1),
                            arrowprops=dict(arrowstyle="->", color="grey"))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, tr in enumerate(trajs):
        c = colours[i % len(colours)]
        t = np.linspace(tr.t0, tr.tf, 400)
        poly = tr.poly_positions(t, ("x", "y")) / k
        ev = tr.eval_states()[tr.axis_rows(("x", "y"))] / k
        ax.plot(*poly, color=c, label=f"{tr.name}: tf = {tr.tf:.1f} s")
        ax.plot(*ev, "o--", color=c, ms=4, lw=0.8, alpha=0.7)
        ax.plot(*poly[:, :1], "s", color=c, ms=7)
        ax.plot(*poly[:, -1:], "*", color=c, ms=11)
    if scenario.separation and closest:
        half = scenario.separation.distance / 2 / k
        names = [tr.name for tr in trajs]
        for pair, entry in closest.items():
            if entry["time_of_min"] is None:
                continue  # the two never exist at the same time
            a, b = pair.split("-")
            for n in (a, b):
                tr = trajs[names.index(n)]
                p = tr.segment_positions(np.array([entry["time_of_min"]]), ("x", "y"))[:, 0] / k
                ax.add_patch(plt.Circle(p, half, fill=False, ls=":", color="k", lw=0.8))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    title = "paths (lines: polynomials; o--: evaluation points and straight segments)"
    if scenario.separation:
        title += f"\ndotted circles: half the separation ({scenario.separation.distance:g} m) at each pair's closest approach"
    ax.set_title(f"{scenario.name}: {title}", fontsize=8)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


def closest_pairs(trajs: list[Trajectory], closest: dict[str, dict[str, float]] | None,
                  limit: int = RELATIVE_MOTION_PAIRS) -> list[tuple[int, int]]:
    """Every pair when there are at most ``limit``, else the ``limit`` pairs whose polynomials come
    closest (by the checks' ``closest`` entries; the first pairs when there are none)."""
    pairs = [(a, b) for a in range(len(trajs)) for b in range(a + 1, len(trajs))]
    if len(pairs) <= limit or not closest:
        return pairs[:limit]
    ratio = {pair: closest.get(f"{trajs[pair[0]].name}-{trajs[pair[1]].name}", {}).get("poly", np.inf)
             for pair in pairs}
    return sorted(sorted(pairs, key=ratio.get)[:limit])


def plot_relative_motion(scenario: Scenario, trajs: list[Trajectory], path: Path,
                         closest: dict[str, dict[str, float]] | None = None) -> Path:
    """``r(b) − r(a)`` for each pair while both exist (the closest ones when there are many), with the
    exclusion region of the zone, in a grid of at most three panels a row."""
    plt = _pyplot()
    sep = scenario.separation
    pairs = closest_pairs(trajs, closest)
    total = len(trajs) * (len(trajs) - 1) // 2
    cols = min(3, len(pairs))
    rows = int(np.ceil(len(pairs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4 * rows), squeeze=False)
    t_all = np.linspace(min(tr.t0 for tr in trajs), max(tr.tf for tr in trajs), 3000)
    for ax, (a, b) in zip(axes.ravel(), pairs):
        ta, tb = trajs[a], trajs[b]
        t = t_all[ta.exists(t_all) & tb.exists(t_all)]
        if sep.shape == "disk":
            ax.add_patch(plt.Circle((0, 0), sep.distance, color="r", alpha=0.25, label="exclusion region"))
        else:
            d = sep.distance
            ax.add_patch(plt.Rectangle((-d, -d), 2 * d, 2 * d, color="r", alpha=0.25, label="exclusion region"))
        seg = tb.segment_positions(t, ("x", "y")) - ta.segment_positions(t, ("x", "y"))
        poly = tb.poly_positions(t, ("x", "y")) - ta.poly_positions(t, ("x", "y"))
        ax.plot(*poly, label="polynomials")
        ax.plot(*seg, "--", lw=1, label="straight segments")
        ax.plot(0, 0, "k+")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{tb.name} relative to {ta.name}", fontsize=9)
        ax.set_xlabel("Δx (m)")
        ax.set_ylabel("Δy (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(pairs):]:
        ax.set_visible(False)
    which = "" if len(pairs) == total else f" ({len(pairs)} closest of {total} pairs)"
    fig.suptitle(f"{scenario.name}: relative motion on a common time grid{which}", fontsize=10)
    return _save(plt, fig, path)


def plot_x_time(scenario: Scenario, trajs: list[Trajectory], path: Path) -> Path:
    """x against time, with the space–time region of every obstacle that has a time window."""
    plt = _pyplot()
    k, unit = _unit(scenario, trajs)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for obs in scenario.obstacles:
        if obs.time is None or "x" not in obs.axes:
            continue
        i = obs.axes.index("x")
        half = obstacle_shape(obs)
        reach = half.radius if isinstance(half, Ball) else np.max(np.abs(half.vertices[:, i]))
        t = np.linspace(*obs.time, 50)
        centre = obs.center[i] + obs.velocity[i] * t
        ax.fill_between(t, (centre - reach) / k, (centre + reach) / k, color="grey", alpha=0.4,
                        label=f"{obs.name}: x-extent while it exists")
    for tr in trajs:
        t = np.linspace(tr.t0, tr.tf, 400)
        ax.plot(t, tr.poly_positions(t, ("x",))[0] / k, label=tr.name)
        ax.plot(tr.eval_times, tr.eval_states()[tr.axis_rows(("x",))[0]] / k, "o", ms=3)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"x ({unit})")
    ax.set_title(f"{scenario.name}: x against time (o: evaluation points)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(plt, fig, path)


def write_figures(scenario: Scenario, trajs: list[Trajectory], folder: Path,
                  closest: dict[str, dict[str, float]] | None = None) -> dict[str, str]:
    """Every figure that applies to the scenario; returns name -> path."""
    folder = Path(folder)
    out = {"trajectories": plot_trajectories(scenario, trajs, folder / "trajectories.png", closest)}
    if scenario.separation and len(trajs) > 1:
        out["relative_motion"] = plot_relative_motion(scenario, trajs, folder / "relative_motion.png", closest)
    if any(o.time is not None and "x" in o.axes for o in scenario.obstacles):
        out["x_time"] = plot_x_time(scenario, trajs, folder / "x_time.png")
    return {k: str(v) for k, v in out.items()}
