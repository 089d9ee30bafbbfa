"""The figures of scenarios.md, written as PNG files (matplotlib is an optional extra).

- ``trajectories.png``: X–Y paths with evaluation points, obstacles (a moving one at t = 0 with an
  arrow along its centre's track), and the separation zones at each pair's closest approach (the
  12 closest pairs when there are more; Fig. 3a, 4a/c/e);
- ``relative_motion.png``: ``r(b) − r(a)`` of every pair (the 12 closest when there are more) on a
  fine common time grid with the exclusion region, which must not be entered (Fig. 4b/d/f);
- ``x_time.png``: x against time with each timed obstacle's space–time region (Fig. 3b).

At any number of vehicles each figure is a few artists (paths and markers as collections, one
legend), laid out by matplotlib's constrained layout, which leaves room for every title.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from modelgen.report.drawing import TOO_CLOSE, obstacle_patch, pyplot, save_figure, scene_unit, vehicle_colours
from modelgen.trajectory.checks import obstacle_shape
from modelgen.trajectory.polar import Ball
from modelgen.trajectory.scenario import ObstacleSpec, Scenario
from modelgen.trajectory.solution import Trajectory

RELATIVE_MOTION_PAIRS = 12  # most panels of the relative-motion figure (the closest pairs when there are more)
ZONE_PAIRS = RELATIVE_MOTION_PAIRS  # most pairs whose zones the paths figure draws (the same closest pairs)
LEGEND_VEHICLES = 12  # the paths figure names each vehicle in its legend up to this many


def plot_trajectories(scenario: Scenario, trajs: list[Trajectory], path: Path,
                      closest: dict[str, dict[str, float]] | None = None) -> Path:
    """X–Y projection: polynomial paths, straight segments, evaluation points, obstacles, zones."""
    plt = pyplot()
    k, unit = scene_unit(scenario, trajs)
    fig, ax = plt.subplots(figsize=(7, 6), layout="constrained")
    horizon = (min(tr.t0 for tr in trajs), max(tr.tf for tr in trajs))
    for obs in scenario.obstacles:
        if {"x", "y"} <= set(obs.axes):
            ax.add_patch(obstacle_patch(obs, k, plt))
            if np.any(obs.velocity != 0):
                t = np.array(obs.time or horizon)
                xy = [obs.axes.index("x"), obs.axes.index("y")]
                track = (obs.center[xy, None] + obs.velocity[xy, None] * t) / k
                ax.plot(*track, ls="--", color="grey", lw=0.8)
                ax.annotate("", xy=track[:, 1], xytext=track.mean(axis=1),
                            arrowprops=dict(arrowstyle="->", color="grey"))
    named = _draw_paths(ax, trajs, k)
    zones = _zone_pairs(trajs, closest) if scenario.separation else []
    if zones:
        _draw_zones(ax, trajs, closest, zones, scenario.separation.distance / 2, k)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    title = "paths (lines: polynomials; o--: evaluation points and straight segments)"
    if zones:
        total = len(trajs) * (len(trajs) - 1) // 2
        which = "each pair's" if len(zones) == total else f"the {len(zones)} closest pairs' (of {total})"
        title += f"\ndotted circles: half the separation ({scenario.separation.distance:g} m) at {which} closest approach"
    if len(trajs) > LEGEND_VEHICLES:
        title += f"\n{len(trajs)} vehicles (squares: starts, stars: goals)"
    ax.set_title(f"{scenario.name}: {title}", fontsize=8)
    obstacles, _ = ax.get_legend_handles_labels()
    if obstacles or named:
        ax.legend(handles=obstacles + named, fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return save_figure(plt, fig, path)


def _draw_paths(ax: Any, trajs: list[Trajectory], k: float) -> list[Any]:
    """Every vehicle's polynomial path, its evaluation points joined by straight segments, its start
    (square) and goal (star), as a few collections whatever the number of vehicles; returns the
    legend's entries, one per vehicle up to ``LEGEND_VEHICLES`` vehicles (handles not drawn)."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    colour = vehicle_colours(len(trajs))
    polys = [tr.poly_positions(np.linspace(tr.t0, tr.tf, 400), ("x", "y")).T / k for tr in trajs]
    evals = [(tr.eval_states()[tr.axis_rows(("x", "y"))] / k).T for tr in trajs]
    ax.add_collection(LineCollection(polys, colors=colour, linewidths=1.5))
    ax.add_collection(LineCollection(evals, colors=colour, linewidths=0.8, linestyles="--", alpha=0.7))
    points = np.concatenate(evals)
    ax.scatter(points[:, 0], points[:, 1], s=16, c=[c for c, e in zip(colour, evals) for _ in e], alpha=0.7)
    ax.scatter([p[0, 0] for p in polys], [p[0, 1] for p in polys], s=49, c=colour, marker="s")
    ax.scatter([p[-1, 0] for p in polys], [p[-1, 1] for p in polys], s=121, c=colour, marker="*")
    ax.autoscale_view()
    if len(trajs) > LEGEND_VEHICLES:
        return []
    return [Line2D([], [], color=c, label=f"{tr.name}: tf = {tr.tf:.1f} s") for tr, c in zip(trajs, colour)]


def _zone_pairs(trajs: list[Trajectory], closest: dict[str, dict[str, float]] | None) -> list[tuple[int, int]]:
    """The pairs whose zones are drawn: the ``ZONE_PAIRS`` closest that exist at the same time."""
    if not closest:
        return []
    together = {pair: entry for pair, entry in closest.items() if entry["time_of_min"] is not None}
    return [(a, b) for a, b in closest_pairs(trajs, together, ZONE_PAIRS) if f"{trajs[a].name}-{trajs[b].name}" in together]


def _draw_zones(ax: Any, trajs: list[Trajectory], closest: dict[str, dict[str, float]],
                pairs: list[tuple[int, int]], half: float, k: float) -> None:
    """Dotted circles of radius ``half`` (m) around both vehicles of each pair at its closest approach
    (straight segments), in the plot's unit of ``k`` metres."""
    from matplotlib.collections import EllipseCollection

    centres = []
    for a, b in pairs:
        when = np.array([closest[f"{trajs[a].name}-{trajs[b].name}"]["time_of_min"]])
        centres += [trajs[v].segment_positions(when, ("x", "y"))[:, 0] for v in (a, b)]
    if centres:
        ax.add_collection(EllipseCollection(2 * half / k, 2 * half / k, 0.0, units="xy", offsets=np.array(centres) / k,
                                            offset_transform=ax.transData, facecolors="none", edgecolors="k",
                                            linestyles=":", linewidths=0.8))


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
    """``relative_motion.png``: the figure of :func:`relative_motion_figure`."""
    return save_figure(pyplot(), relative_motion_figure(scenario, trajs, closest), path)


def relative_motion_figure(scenario: Scenario, trajs: list[Trajectory],
                           closest: dict[str, dict[str, float]] | None = None) -> Any:
    """``r(b) − r(a)`` for each pair while both exist (the closest ones when there are many), with the
    exclusion region of the zone, in a grid of at most three panels a row under the overall title,
    and one legend for all panels."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    sep = scenario.separation
    pairs = closest_pairs(trajs, closest)
    total = len(trajs) * (len(trajs) - 1) // 2
    cols = min(3, len(pairs))
    rows = int(np.ceil(len(pairs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4 * rows + 0.6), squeeze=False, layout="constrained")
    t_all = np.linspace(min(tr.t0 for tr in trajs), max(tr.tf for tr in trajs), 3000)
    for ax, (a, b) in zip(axes.ravel(), pairs):
        ta, tb = trajs[a], trajs[b]
        t = t_all[ta.exists(t_all) & tb.exists(t_all)]
        if sep.shape == "disk":
            ax.add_patch(plt.Circle((0, 0), sep.distance, color=TOO_CLOSE, alpha=0.25, label="exclusion region"))
        else:
            d = sep.distance
            ax.add_patch(plt.Rectangle((-d, -d), 2 * d, 2 * d, color=TOO_CLOSE, alpha=0.25, label="exclusion region"))
        seg = tb.segment_positions(t, ("x", "y")) - ta.segment_positions(t, ("x", "y"))
        poly = tb.poly_positions(t, ("x", "y")) - ta.poly_positions(t, ("x", "y"))
        ax.plot(*poly, label="polynomials")
        ax.plot(*seg, "--", lw=1, label="straight segments")
        ax.plot(0, 0, "k+")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{tb.name} relative to {ta.name}", fontsize=9, y=1.0, pad=4)  # a set y: no search for room
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(pairs):]:
        ax.set_visible(False)
    which = "" if len(pairs) == total else f" ({len(pairs)} closest of {total} pairs)"
    fig.suptitle(f"{scenario.name}: relative motion on a common time grid, Δx and Δy (m){which}", fontsize=10)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=3, fontsize=8)
    return fig


def plot_x_time(scenario: Scenario, trajs: list[Trajectory], path: Path) -> Path:
    """x against time, with the space–time region of every obstacle that has a time window."""
    plt = pyplot()
    k, unit = scene_unit(scenario, trajs)
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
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
    for tr, colour in zip(trajs, vehicle_colours(len(trajs))):
        t = np.linspace(tr.t0, tr.tf, 400)
        ax.plot(t, tr.poly_positions(t, ("x",))[0] / k, color=colour, label=tr.name)
        ax.plot(tr.eval_times, tr.eval_states()[tr.axis_rows(("x",))[0]] / k, "o", color=colour, ms=3)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"x ({unit})")
    ax.set_title(f"{scenario.name}: x against time (o: evaluation points)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(plt, fig, path)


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
