"""The animated encounter: ``animation.html`` (self-contained SVG, time slider, play/pause, speed)
and the same animation as ``animation.gif`` (matplotlib's Pillow writer).

Both draw the frames of :func:`frame_data`: every vehicle's x–y position on the collocation
polynomials (the interpolant the checks use) at equally spaced times over the whole encounter,
its separation disk (half the separation, so that two disks overlap exactly when a pair is closer
than the separation), obstacles while they exist (moving ones moving), the pairs closer than the
separation (in :data:`~modelgen.report.drawing.TOO_CLOSE`, a colour no vehicle has), and the
minimum pairwise separation ratio against time.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.report.drawing import TOO_CLOSE, obstacle_patch, pyplot, scene_unit, vehicle_colours
from modelgen.templating import render_template
from modelgen.trajectory.checks import zone_shape
from modelgen.trajectory.scenario import ObstacleSpec, Scenario
from modelgen.trajectory.solution import Trajectory

FRAMES = 240  # frames of the page, equally spaced in time over the encounter
GIF_FRAMES = 120  # frames of the GIF: the same animation at half the page's frame rate
PLAYBACK_S = 12.0  # wall seconds for the whole encounter at speed 1
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)
CLOSE_BELOW = 1.0 - 1e-6  # a pair is highlighted when its ratio is below this
LABELS_APART_BELOW = 3.0  # the page turns the names of a pair below this ratio away from each other
LABELS_UP_TO = 12  # vehicle names are shown by default up to this many vehicles
CHART_WIDTH, CHART_HEIGHT, CHART_PAD, CHART_TOP = 1000.0, 150.0, 36.0, 10.0
CHART_LINEAR_UP_TO, CHART_LINEAR_SHARE = 2.0, 0.7  # the chart is linear up to this ratio, in this share of its height
CHART_TICK_GAP = 12.0  # least distance between the chart's tick labels, in its units (about pixels)
# The title and controls above the map and the chart below it take this much of the window's height
# (em): the map is as tall as the rest. At 1280 x 1000 px (a viewport of 1280 x 857) that leaves it
# at most this room (px), which sizes its dots and text.
STAGE_OTHER_EM, STAGE_ROOM_PX = 17.5, (1150.0, 577.0)
DOT_PX, LABEL_PX, SCALE_PX = 4.6, 13.8, 12.6


@dataclass(frozen=True)
class Frames:
    """The animation's data: ``times`` (F), x–y ``positions`` (F × V × 2, NaN while a vehicle does
    not exist), ``ratio`` (F: the minimum pairwise separation ratio, infinite while fewer than two
    vehicles coexist), ``close`` (per frame, the vehicle index pairs below the separation) and
    ``near`` (per frame, the pairs below ``LABELS_APART_BELOW``)."""

    times: np.ndarray
    positions: np.ndarray
    ratio: np.ndarray
    close: list[list[tuple[int, int]]]
    near: list[list[tuple[int, int]]]


def frame_times(trajs: list[Trajectory], count: int = FRAMES) -> np.ndarray:
    """``count`` equally spaced times from the first start to the last finish."""
    return np.linspace(min(tr.t0 for tr in trajs), max(tr.tf for tr in trajs), count)


def frame_data(scenario: Scenario, trajs: list[Trajectory], count: int = FRAMES) -> Frames:
    """Positions on the polynomials, minimum separation ratio and close pairs at ``count`` times."""
    times = frame_times(trajs, count)
    alive = np.array([tr.exists(times) for tr in trajs])  # V × F
    positions = np.stack([tr.poly_positions(times, ("x", "y")).T for tr in trajs], axis=1)
    positions[~alive.T] = np.nan
    sep = scenario.separation
    ratio = np.full(count, np.inf)
    close: list[list[tuple[int, int]]] = [[] for _ in range(count)]
    near: list[list[tuple[int, int]]] = [[] for _ in range(count)]
    if sep is not None and len(trajs) > 1:
        zone = np.stack([tr.poly_positions(times, sep.axes).T for tr in trajs], axis=1)  # F × V × D
        first, second = np.triu_indices(len(trajs), k=1)
        pair_ratio = zone_shape(sep).gauge(zone[:, second] - zone[:, first])  # F × P
        pair_ratio[~(alive[first] & alive[second]).T] = np.inf
        ratio = pair_ratio.min(axis=1)
        for frame, pair in zip(*np.nonzero(pair_ratio < CLOSE_BELOW)):
            close[frame].append((int(first[pair]), int(second[pair])))
        for frame, pair in zip(*np.nonzero(pair_ratio < LABELS_APART_BELOW)):
            near[frame].append((int(first[pair]), int(second[pair])))
    return Frames(times, positions, ratio, close, near)


def _view(positions: np.ndarray, radius: float) -> tuple[float, float, float, float]:
    """The SVG view box (x, -y flipped) around all positions and disks, padded, at most 3:1."""
    lo, hi = np.nanmin(positions, axis=(0, 1)) - radius, np.nanmax(positions, axis=(0, 1)) + radius
    span = np.maximum(hi - lo, 1e-9)
    span = np.maximum(span, span[::-1] / 3.0) * 1.08
    middle = (lo + hi) / 2
    return float(middle[0] - span[0] / 2), float(-middle[1] - span[1] / 2), float(span[0]), float(span[1])


def _obstacle(obs: ObstacleSpec, times: np.ndarray) -> dict[str, Any] | None:
    """The obstacle's x–y footprint as SVG (y flipped) at t = 0, and per frame its offset and whether it exists."""
    if not {"x", "y"} <= set(obs.axes):
        return None
    xy = [obs.axes.index("x"), obs.axes.index("y")]
    cx, cy = obs.center[xy]
    if obs.shape == "box":
        hx, hy = obs.size[xy]
        element = f'<rect x="{cx - hx:g}" y="{-cy - hy:g}" width="{2 * hx:g}" height="{2 * hy:g}"/>'
    elif obs.shape in ("disk", "ball"):
        element = f'<circle cx="{cx:g}" cy="{-cy:g}" r="{obs.size[0]:g}"/>'
    else:
        points = " ".join(f"{x:g},{-y:g}" for x, y in obs.size[:, xy])
        element = f'<polygon points="{points}"/>'
    exists = np.ones(len(times), bool) if obs.time is None else (times >= obs.time[0]) & (times <= obs.time[1])
    window = "permanent" if obs.time is None else f"t ∈ [{obs.time[0]:g}, {obs.time[1]:g}] s"
    return {"name": obs.name, "element": element, "window": window, "moving": bool(np.any(obs.velocity[xy] != 0)),
            "exists": exists.tolist(), "dx": _rounded(obs.velocity[xy[0]] * times),
            "dy": _rounded(-obs.velocity[xy[1]] * times)}


def _rounded(values: np.ndarray, digits: int = 3) -> list[float | None]:
    """JSON-ready values, None where not finite."""
    return [round(float(v), digits) if np.isfinite(v) else None for v in values]


@dataclass(frozen=True)
class RatioScale:
    """The charts' scale of the minimum separation ratio: linear from ``low`` (just below the
    minimum) to ``CHART_LINEAR_UP_TO`` in ``share`` of the height (the range that matters, near 1),
    logarithmic above, up to the maximum ``high``."""

    low: float
    high: float
    share: float

    @classmethod
    def of(cls, ratio: np.ndarray) -> RatioScale:
        """The scale for the finite values of ``ratio`` (at least one)."""
        finite = ratio[np.isfinite(ratio)]
        high = max(float(finite.max()), CHART_LINEAR_UP_TO)
        share = CHART_LINEAR_SHARE if high > CHART_LINEAR_UP_TO * 1.01 else 1.0
        return cls(float(np.floor(min(float(finite.min()), 0.9) * 10) / 10), high, share)

    def fraction(self, ratio: Any) -> np.ndarray:
        """Where ``ratio`` sits, from 0 (``low``) to 1 (``high``); below ``low`` it stays at 0."""
        split, r = CHART_LINEAR_UP_TO, np.maximum(np.asarray(ratio, dtype=float), self.low)
        above = np.log(np.maximum(r, split) / split) / np.log(max(self.high / split, 1 + 1e-12))
        return np.where(r <= split, (r - self.low) / (split - self.low) * self.share, self.share + above * (1 - self.share))

    def ratio_at(self, fraction: Any) -> np.ndarray:
        """The inverse of :meth:`fraction`."""
        split, f = CHART_LINEAR_UP_TO, np.asarray(fraction, dtype=float)
        above = split * (self.high / split) ** ((f - self.share) / max(1 - self.share, 1e-12))
        return np.where(f <= self.share, self.low + f / self.share * (split - self.low), above)

    def ticks(self, height: float, gap: float) -> list[float]:
        """Tick ratios for a chart ``height`` high, at least ``gap`` apart: 1, the change of scale and
        the minimum first, then steps of the linear part and powers of 2 above it."""
        split = CHART_LINEAR_UP_TO
        step = 0.25 if split - self.low <= 1.25 else 0.5
        linear = np.arange(np.ceil(self.low / step) * step, split + 1e-9, step)
        logarithmic = [2.0 ** k for k in range(2, 64) if 2.0 ** k <= self.high] if self.share < 1 else []
        kept: list[float] = []
        for r in (1.0, split, self.low, *linear, *logarithmic):
            if all(abs(self.fraction(r) - self.fraction(other)) * height >= gap for other in kept):
                kept.append(float(r))
        return kept


def _chart(data: Frames, checks: dict[str, Any] | None) -> dict[str, Any] | None:
    """The minimum-ratio chart in its own coordinates, on a :class:`RatioScale`: the curve as an SVG
    path over the frames from the first to the last where two vehicles or more exist, the ratio-1
    line, ticks, and the checks' minimum (dense grid, polished) as a point."""
    finite = np.isfinite(data.ratio)
    if not finite.any():
        return None
    present = np.flatnonzero(finite)
    t0, t1 = data.times[present[0]], data.times[present[-1]]
    scale = RatioScale.of(data.ratio)
    bottom = CHART_HEIGHT - 20

    def x_of(t: float) -> float:
        return CHART_PAD + (t - t0) / max(t1 - t0, 1e-12) * (CHART_WIDTH - 2 * CHART_PAD)

    def y_of(r: float) -> float:
        return round(bottom - float(scale.fraction(r)) * (bottom - CHART_TOP), 1)

    commands, pen_down = [], False
    for t, r, ok in zip(data.times, data.ratio, finite):
        if ok:
            commands.append(f"{'L' if pen_down else 'M'}{x_of(t):.1f},{y_of(r):.1f}")
        pen_down = bool(ok)
    minimum = None
    if checks and checks.get("pairs"):
        pair, entry = min(checks["pairs"].items(), key=lambda item: item[1]["poly"])
        if entry["time_of_min_poly"] is not None:
            minimum = {"x": x_of(entry["time_of_min_poly"]), "y": y_of(entry["poly"]), "pair": pair,
                       "ratio": entry["poly"], "time": entry["time_of_min_poly"]}
    ticks = [{"y": y_of(r), "label": f"{r:g}"} for r in scale.ticks(bottom - CHART_TOP, CHART_TICK_GAP)]
    split = scale.share < 1
    return {"path": " ".join(commands), "one": y_of(1.0), "split": y_of(CHART_LINEAR_UP_TO) if split else None,
            "ticks": ticks, "minimum": minimum, "left": CHART_PAD, "right": CHART_WIDTH - CHART_PAD,
            "bottom": bottom, "top": CHART_TOP, "t0": float(t0), "t1": float(t1), "cursor": x_of(t0),
            "start": f"{t0:.1f}", "end": f"{t1:.1f}", "width": CHART_WIDTH, "height": CHART_HEIGHT,
            "linear_up_to": f"{CHART_LINEAR_UP_TO:g}"}


def _units_per_px(view: tuple[float, float, float, float]) -> float:
    """User units per screen pixel on the map panel at 1280 x 1000 px, which fits the view into ``STAGE_ROOM_PX``."""
    return max(view[2] / STAGE_ROOM_PX[0], view[3] / STAGE_ROOM_PX[1])


def _scale_bar(view: tuple[float, float, float, float]) -> dict[str, Any]:
    """A round length about a fifth of the view's width, placed at its lower left."""
    x, y, width, height = view
    raw = width / 5
    step = 10 ** np.floor(np.log10(raw))
    length = max(m * step for m in (1, 2, 5) if m * step <= raw)
    label = f"{length / 1000:g} km" if length >= 1000 else f"{length:g} m"
    return {"x": x + width * 0.03, "y": y + height * 0.96, "length": float(length), "label": label,
            "font": _units_per_px(view) * SCALE_PX}


def page_context(scenario: Scenario, trajs: list[Trajectory], separation_checks: dict[str, Any] | None = None,
                 count: int = FRAMES) -> dict[str, Any]:
    """Everything ``animation.html.j2`` renders: the static SVG and the per-frame data as JSON."""
    data = frame_data(scenario, trajs, count)
    sep = scenario.separation
    radius = sep.distance / 2 if sep else 0.0
    view = _view(data.positions, radius)
    palette = vehicle_colours(len(trajs))
    first = data.positions[0]
    vehicles = [{"name": tr.name, "colour": palette[v], "start": float(tr.t0), "finish": float(tr.tf),
                 "path": "M" + " L".join(f"{x:.2f},{-y:.2f}" for x, y in data.positions[:, v] if np.isfinite(x)),
                 "x": first[v, 0], "y": first[v, 1], "present": bool(np.isfinite(first[v, 0]))}
                for v, tr in enumerate(trajs)]
    obstacles = [o for o in (_obstacle(obs, data.times) for obs in scenario.obstacles) if o is not None]
    payload = {
        "times": _rounded(data.times, 6),
        "x": [_rounded(data.positions[:, v, 0]) for v in range(len(trajs))],
        "y": [_rounded(data.positions[:, v, 1]) for v in range(len(trajs))],
        "ratio": _rounded(data.ratio, 4),
        "close": [[index for pair in pairs for index in pair] for pairs in data.close],
        "near": [[index for pair in pairs for index in pair] for pairs in data.near],
        "obstacles": [{"exists": o["exists"], "dx": o["dx"], "dy": o["dy"]} for o in obstacles],
        "playback_s": PLAYBACK_S,
    }
    return {"scenario": scenario, "vehicles": vehicles, "obstacles": obstacles, "view": view,
            "dot": _units_per_px(view) * DOT_PX, "font": _units_per_px(view) * LABEL_PX, "radius": radius,
            "aspect": view[2] / view[3], "other_em": STAGE_OTHER_EM, "too_close": TOO_CLOSE,
            "zone": sep.shape if sep else None, "separation": sep, "checks": separation_checks,
            "chart": _chart(data, separation_checks), "scale": _scale_bar(view), "speeds": SPEEDS,
            "labels": len(trajs) <= LABELS_UP_TO, "frames": count, "t0": data.times[0], "t1": data.times[-1],
            "data": json.dumps(payload, separators=(",", ":")).replace("</", "<\\/")}


def write_animation(scenario: Scenario, trajs: list[Trajectory], folder: Path,
                    separation_checks: dict[str, Any] | None = None) -> Path:
    """Write ``folder/animation.html`` (self-contained); ``separation_checks`` is the ``separation``
    entry of the checks, whose polished minimum the chart marks."""
    path = Path(folder) / "animation.html"
    path.write_text(render_template("animation.html.j2", **page_context(scenario, trajs, separation_checks)))
    return path


def write_gif(scenario: Scenario, trajs: list[Trajectory], folder: Path, frames: int = GIF_FRAMES) -> Path:
    """Write ``folder/animation.gif``: the page's animation (800 × 600 px) at ``frames`` times,
    played in ``PLAYBACK_S`` seconds, with matplotlib's Pillow animation writer.

    The still parts (axes, paths, chart) are drawn once; each frame redraws only the moving
    artists over them (blitting), which is what keeps a GIF of hundreds of frames to seconds.
    """
    from matplotlib.animation import PillowWriter
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle
    from PIL import Image

    class CanvasWriter(PillowWriter):
        """The Pillow writer, grabbing the canvas as blitted instead of redrawing the whole figure, and
        quantizing each frame by octree (Pillow's default median cut takes 0.1 s a frame)."""

        def grab_frame(self, **savefig_kwargs: Any) -> None:
            canvas = self.fig.canvas
            image = Image.frombuffer("RGBA", canvas.get_width_height(), bytes(canvas.buffer_rgba()), "raw", "RGBA", 0, 1)
            self._frames.append(image.convert("RGB").quantize(255, method=Image.Quantize.FASTOCTREE))

    plt = pyplot()
    data = frame_data(scenario, trajs, frames)
    k, unit = scene_unit(scenario, trajs)
    sep = scenario.separation
    x, y, width, height = _view(data.positions, sep.distance / 2 if sep else 0.0)
    has_chart = sep is not None and bool(np.isfinite(data.ratio).any())
    fig = plt.figure(figsize=(8, 6), dpi=100)
    ax = fig.add_axes((0.09, 0.33, 0.88, 0.6) if has_chart else (0.09, 0.08, 0.88, 0.85))
    palette = vehicle_colours(len(trajs))
    obstacles = [(obs, ax.add_patch(obstacle_patch(obs, k, plt))) for obs in scenario.obstacles
                 if {"x", "y"} <= set(obs.axes)]
    centres = [np.asarray(patch.center if isinstance(patch, Circle) else patch.get_xy()) for _, patch in obstacles]
    markers, disks = [], []
    for v in range(len(trajs)):
        ax.plot(*(data.positions[:, v].T / k), color=palette[v], lw=0.7, alpha=0.35)
        markers.append(ax.plot([], [], "o", color=palette[v], ms=4)[0])
        if sep is not None:
            disks.append(ax.add_patch(plt.Circle((0, 0), sep.distance / 2 / k, color=palette[v], alpha=0.25)))
    pairs = ax.add_collection(LineCollection([], colors=TOO_CLOSE, linewidths=2))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(x / k, (x + width) / k)
    ax.set_ylim(-(y + height) / k, -y / k)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.grid(alpha=0.3)
    title = ax.text(0.5, 1.02, "", transform=ax.transAxes, ha="center", fontsize=9)
    moving = [patch for _, patch in obstacles] + markers + disks + [pairs, title]
    cursor = None
    if has_chart:
        chart = fig.add_axes((0.09, 0.07, 0.88, 0.18))
        ratio = np.where(np.isfinite(data.ratio), data.ratio, np.nan)
        scale = RatioScale.of(data.ratio)
        chart.set_yscale("function", functions=(scale.fraction, scale.ratio_at))
        chart.plot(data.times, ratio, color="k", lw=1)
        chart.axhline(1.0, color=TOO_CLOSE, ls="--", lw=0.8)
        chart.set_ylim(scale.low, scale.high)
        chart.set_yticks(scale.ticks(0.18 * 600, 9.0), [f"{r:g}" for r in scale.ticks(0.18 * 600, 9.0)])
        chart.minorticks_off()
        present = data.times[np.isfinite(data.ratio)]
        chart.set_xlim(present[0], present[-1])
        chart.set_xlabel("t (s)", fontsize=8)
        chart.set_ylabel("min ratio", fontsize=8)
        chart.tick_params(labelsize=7)
        cursor = chart.axvline(data.times[0], color="tab:blue")
        moving.append(cursor)
    for artist in moving:
        artist.set_animated(True)

    def draw(frame: int) -> None:
        t = data.times[frame]
        for v, position in enumerate(data.positions[frame] / k):
            present = bool(np.isfinite(position[0]))
            markers[v].set_data([position[0]], [position[1]])
            markers[v].set_visible(present)
            if disks:
                disks[v].center = tuple(position)
                disks[v].set_visible(present)
        for (obs, patch), centre in zip(obstacles, centres):
            offset = obs.velocity[[obs.axes.index("x"), obs.axes.index("y")]] * t / k
            if isinstance(patch, Circle):
                patch.center = tuple(centre + offset)
            else:
                patch.set_xy(centre + offset)
            patch.set_visible(obs.time is None or obs.time[0] <= t <= obs.time[1])
        pairs.set_segments([data.positions[frame, [a, b]] / k for a, b in data.close[frame]])
        ratio = "" if not np.isfinite(data.ratio[frame]) else f", min separation ratio {data.ratio[frame]:.2f}"
        title.set_text(f"{scenario.name}: t = {t:.1f} s{ratio}")
        if cursor is not None:
            cursor.set_xdata([t, t])

    path = Path(folder) / "animation.gif"
    writer = CanvasWriter(fps=frames / PLAYBACK_S)
    with writer.saving(fig, path, dpi=100):
        fig.canvas.draw()
        background = fig.canvas.copy_from_bbox(fig.bbox)
        for frame in range(frames):
            fig.canvas.restore_region(background)
            draw(frame)
            for artist in moving:
                fig.draw_artist(artist)
            writer.grab_frame()
    plt.close(fig)
    return path
