"""animation.html and animation.gif from solved trajectories: the frames, the page's content, the GIF."""
from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from modelgen.report import animation
from modelgen.trajectory import SolveOptions, solve_scenario


@pytest.fixture(scope="module")
def case2():
    return solve_scenario("table1_case2", SolveOptions(plots=False))


@pytest.fixture(scope="module")
def fig3():
    return solve_scenario("fig3_obstacles", SolveOptions(plots=False))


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
