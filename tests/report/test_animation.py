"""animation.html and animation.gif from solved trajectories: the frames, the page's content, the GIF."""
from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from modelgen.report import animation, drawing
from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, solve_scenario
from modelgen.trajectory.pipeline import initial_guesses


@pytest.fixture(scope="module")
def case2():
    return solve_scenario("table1_case2", SolveOptions())


@pytest.fixture(scope="module")
def fig3():
    return solve_scenario("fig3_obstacles", SolveOptions())


def page_data(path) -> dict:
    """The per-frame JSON the page embeds."""
    text = path.read_text()
    return json.loads(re.search(r'<script type="application/json" id="frames">(.*?)</script>', text, re.S).group(1))


def test_frames_follow_the_polynomials(case2):
    data = animation.frame_data(case2.scenario, case2.trajectories)
    assert len(data.times) >= 200
    for v, tr in enumerate(case2.trajectories):
        inside = tr.exists(data.times)
        expected = tr.poly_positions(data.times[inside], ("x", "y")).T
        np.testing.assert_allclose(data.positions[inside, v], expected)
        assert np.isnan(data.positions[~inside, v]).all()


def test_minimum_ratio_and_close_pairs_agree_with_the_checks(case2):
    data = animation.frame_data(case2.scenario, case2.trajectories)
    checks = case2.checks["separation"]
    finite = data.ratio[np.isfinite(data.ratio)]
    assert finite.min() >= checks["min_ratio_poly"] - 1e-9  # the frames are samples; the checks are polished
    assert finite.min() <= checks["min_ratio_poly"] + 0.05
    assert all(bool(pairs) == (ratio < animation.CLOSE_BELOW) for pairs, ratio in zip(data.close, data.ratio))


def test_page_is_self_contained_with_one_marker_per_vehicle(case2, tmp_path):
    path = animation.write_animation(case2.scenario, case2.trajectories, tmp_path, case2.checks["separation"])
    text = path.read_text()
    assert path.name == "animation.html"
    assert not re.search(r'(src|href)\s*=\s*"(https?:)?//', text) and "<link" not in text
    for tr in case2.trajectories:
        assert f'data-vehicle="{tr.name}"' in text
    data = page_data(path)
    assert len(data["times"]) == animation.FRAMES >= 200
    assert len(data["x"]) == len(case2.trajectories) and all(len(x) == animation.FRAMES for x in data["x"])


def test_obstacles_exist_only_in_their_window_and_move(fig3, tmp_path):
    large = next(o for o in fig3.scenario.obstacles if o.name == "large")
    moving = replace(large, velocity=np.array([-20.0, 5.0]))
    scenario = replace(fig3.scenario, obstacles=(*fig3.scenario.obstacles[:1], moving))
    data = page_data(animation.write_animation(scenario, fig3.trajectories, tmp_path))
    times = np.array(data["times"])
    permanent, timed = data["obstacles"]
    assert all(permanent["exists"]) and permanent["dx"] == [0.0] * len(times)
    np.testing.assert_array_equal(timed["exists"], (times >= 0.0) & (times <= 360.0))
    np.testing.assert_allclose(timed["dx"], -20.0 * times, atol=1e-3)
    np.testing.assert_allclose(timed["dy"], -5.0 * times, atol=1e-3)  # SVG's y points down


def test_gif_has_the_frames_and_size_asked_for(case2, tmp_path):
    path = animation.write_gif(case2.scenario, case2.trajectories, tmp_path, frames=24)
    assert path == tmp_path / "animation.gif"
    with Image.open(path) as gif:
        assert gif.n_frames == 24
        assert gif.size == (800, 600)


def lab(colour: str) -> np.ndarray:
    """CIE L*a*b* (D65) of an sRGB ``#rrggbb``: distances in it follow how different colours look."""
    rgb = np.array([int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear
    f = np.cbrt(np.maximum(xyz / np.array([0.95047, 1.0, 1.08883]), (6 / 29) ** 3))
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


@pytest.mark.parametrize("count", [1, 4, 10, 11, 50, 100, 400])
def test_no_vehicle_has_the_too_close_colour(count):
    """Every vehicle colour is far from the too-close red (CIE76 distance over 35; the old a1, #b62020, was 27)."""
    colours = drawing.vehicle_colours(count)
    assert len(colours) == count and all(re.fullmatch(r"#[0-9a-f]{6}", c) for c in colours)
    assert len(set(colours)) == count or count > 100  # hues a golden angle apart repeat in 8 bits beyond
    assert min(np.linalg.norm(lab(c) - lab(drawing.TOO_CLOSE)) for c in colours) > 35


@pytest.fixture(scope="module")
def crossing50():
    scenario = build("crossing", n=50, seed=0)
    return scenario, initial_guesses(scenario)


def test_ratio_chart_spans_its_axis_and_shows_the_range_near_one(crossing50):
    """The curve runs from the chart's left edge to its right (the frames where two vehicles exist),
    follows the ratio without a flat cap, and gives the range from its minimum to 2 (where 1 is)
    most of its height."""
    scenario, trajs = crossing50
    data = animation.frame_data(scenario, trajs)
    chart = animation.page_context(scenario, trajs)["chart"]
    points = np.array([[float(v) for v in step[1:].split(",")] for step in chart["path"].split()])
    assert points[0, 0] == pytest.approx(chart["left"]) and points[-1, 0] == pytest.approx(chart["right"])
    finite = data.ratio[np.isfinite(data.ratio)]
    assert len(points) == len(finite)
    assert finite.max() > 8  # this encounter's ratio goes far above the old cap of 4
    order = np.argsort(finite, kind="stable")
    assert np.all(np.diff(points[order, 1]) <= 0.1)  # a higher ratio is never drawn lower
    distinct = np.unique(np.round(finite[finite > 4], 1))
    assert len(np.unique(points[np.isin(np.round(finite, 1), distinct), 1])) > len(distinct) // 2  # not flat above 4
    assert min(points[:, 1]) == pytest.approx(chart["top"], abs=0.1)
    height = chart["bottom"] - chart["top"]
    y_of_two = next(tick["y"] for tick in chart["ticks"] if tick["label"] == "2")
    assert chart["bottom"] - y_of_two >= 0.65 * height and chart["bottom"] > chart["one"] > y_of_two
