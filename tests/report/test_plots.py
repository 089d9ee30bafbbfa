"""The PNG figures: no warnings at any size, and the relative-motion figure's overall title clear of its panels."""
from __future__ import annotations

import functools
import warnings

import pytest
from PIL import Image

from modelgen.report import drawing, plots
from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, solve_scenario

pytest.importorskip("matplotlib")


@functools.lru_cache(maxsize=None)
def _solved(name: str):
    scenario = build("crossing", n=100, seed=0) if name == "crossing_100" else name
    return solve_scenario(scenario, SolveOptions())


@pytest.fixture(scope="module", params=["table1_case3", "fig3_obstacles", "crossing_100"])
def solved(request):
    return _solved(request.param)


@pytest.fixture(scope="module", params=["table1_case3", "crossing_100"])
def solved_pairs(request):
    """The cases with vehicle pairs, the ones that have a relative-motion figure."""
    return _solved(request.param)


def test_figures_raise_no_warnings(solved, tmp_path):
    sep = solved.checks["separation"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        figures = plots.write_figures(solved.scenario, solved.trajectories, tmp_path, sep["pairs"] if sep else None)
    assert [str(w.message) for w in caught] == []
    for path in figures.values():
        with Image.open(path) as image:
            assert min(image.size) > 300


def test_overall_title_is_clear_of_the_panels(solved_pairs):
    solved = solved_pairs
    sep = solved.checks["separation"]
    fig = plots.relative_motion_figure(solved.scenario, solved.trajectories, sep["pairs"])
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle.get_window_extent(renderer)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == min(len(plots.closest_pairs(solved.trajectories, sep["pairs"])), plots.RELATIVE_MOTION_PAIRS)
    for ax in visible:
        assert ax.title.get_window_extent(renderer).y1 < title.y0
        assert ax.get_tightbbox(renderer).y1 < title.y0
    legend = fig.legends[0].get_window_extent(renderer)
    assert all(ax.get_tightbbox(renderer).y0 > legend.y1 for ax in visible)
    drawing.pyplot().close(fig)
