"""The table1 report, animation.html and the sweep report in a real browser: Debian's headless Chromium, driven by Selenium.

Each page is loaded from disk at 1280 px and checked for JavaScript errors, horizontal overflow
and a blank screenshot; the animation's slider must move the vehicles as the trajectories say,
and 50 vehicles must be drawn in a median of under 33 ms a frame.
"""
from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageStat

from modelgen.report import animation
from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, solve_scenario
from modelgen.trajectory.pipeline import initial_guesses

CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
WIDTH = 1280
FRAME_BUDGET_MS = 33.0
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """One headless Chromium for the module, with a fresh profile, its window 1280 px wide."""
    webdriver = pytest.importorskip("selenium.webdriver")
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        message = "Debian's chromium and chromium-driver are not installed (bash setup.sh installs them)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}",
                 f"--window-size={WIDTH},1000"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(str(CHROMEDRIVER)))
    yield driver
    driver.quit()


FRAME_NOW = "Number(document.getElementById('scene').dataset.frame)"


def wait_until(browser, condition, seconds: float = 120) -> None:
    """Poll ``condition(browser)`` until it holds (a generous limit: a loaded machine is slow, not wrong)."""
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(browser, seconds, poll_frequency=0.1).until(condition)


def after_animation_frames(browser, count: int) -> int:
    """The scene's frame once the browser has drawn ``count`` more animation frames."""
    return browser.execute_async_script(f"""
        const done = arguments[arguments.length - 1];
        let seen = 0;
        function tick() {{ if (++seen >= {count}) done({FRAME_NOW}); else requestAnimationFrame(tick); }}
        requestAnimationFrame(tick);""")


def load(browser, path: Path) -> None:
    """Open a page from disk, with the browser log emptied first."""
    browser.get_log("browser")
    browser.get(path.resolve().as_uri())
    assert browser.execute_script("return document.readyState") == "complete"


def javascript_errors(browser) -> list[dict]:
    return [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]


def assert_fits(browser) -> None:
    """No horizontal overflow at 1280 px: the page, and every table inside its own box."""
    assert browser.execute_script("return window.innerWidth") == WIDTH
    assert browser.execute_script("return document.documentElement.scrollWidth <= window.innerWidth")
    overflowing = browser.execute_script("""
        return Array.from(document.querySelectorAll('table, svg, img')).filter(e => {
            const box = e.getBoundingClientRect();
            const parent = e.parentElement;
            return box.right > window.innerWidth + 0.5 || parent.scrollWidth > parent.clientWidth + 0.5;
        }).map(e => e.id || e.alt || e.tagName);""")
    assert overflowing == []


def assert_not_blank(browser, path: Path) -> None:
    browser.save_screenshot(str(path))
    with Image.open(path) as shot:
        rgb = shot.convert("RGB")
        assert rgb.size[0] == WIDTH
        assert max(ImageStat.Stat(rgb).stddev) > 10
        assert len(rgb.getcolors(maxcolors=1 << 20) or []) > 50


def set_frame(browser, frame: int) -> None:
    browser.execute_script("const s = document.getElementById('slider'); s.value = arguments[0];"
                           "s.dispatchEvent(new Event('input'));", frame)


def markers(browser) -> tuple[float, dict[str, tuple[float, float] | None]]:
    """The scene's current time and each vehicle marker's data-x/data-y (None while hidden)."""
    time_now, entries = browser.execute_script("""
        return [Number(document.getElementById('scene').dataset.time),
                Array.from(document.querySelectorAll('[data-vehicle]')).map(
                    m => [m.dataset.vehicle, m.dataset.x, m.dataset.y])];""")
    return time_now, {name: None if x == "" else (float(x), float(y)) for name, x, y in entries}


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """``modelgen table1`` on the first two cases, as a user runs it."""
    out = tmp_path_factory.mktemp("table1")
    subprocess.run([sys.executable, "-m", "modelgen", "table1", "--out", str(out), "--cases", "table1_case1",
                    "table1_case2"], check=True, capture_output=True, text=True, timeout=600)
    return out


@pytest.fixture(scope="module")
def case2_page(tmp_path_factory):
    outcome = solve_scenario("table1_case2", SolveOptions())
    path = animation.write_animation(outcome.scenario, outcome.trajectories, tmp_path_factory.mktemp("case2"),
                                     outcome.checks["separation"])
    return outcome, path


def test_table1_report_fits_and_shows_readable_figures(browser, report, tmp_path):
    load(browser, report / "report.html")
    assert javascript_errors(browser) == []
    assert browser.execute_script("return document.querySelectorAll('table').length") == 2
    assert_fits(browser)
    figures = browser.execute_script("""
        return Array.from(document.querySelectorAll('figure img')).map(
            i => [i.alt, i.width, i.naturalWidth, i.closest('.figures').clientWidth]);""")
    assert {name for name, *_ in figures} >= {"trajectories", "relative_motion"}
    for name, width, natural, room in figures:
        if name == "relative_motion":  # full width, or its natural size when smaller
            assert width >= min(natural, room) - 2
    assert_not_blank(browser, tmp_path / "report.png")


def test_table1_report_names_the_linear_solver_of_each_case(browser, report):
    load(browser, report / "report.html")
    cells = browser.execute_script("""
        return Array.from(document.querySelectorAll('table')).map(t => {
            const column = Array.from(t.rows[0].cells).findIndex(c => c.textContent.trim() === 'linear solver');
            return Array.from(t.rows).slice(1).map(r => r.cells[column].textContent.trim());
        });""")
    assert cells == [["ldlt", "ldlt"], ["ldlt", "ldlt"]]


def test_table1_report_links_each_animation(browser, report):
    """The pipeline writes animation.html whenever plots are on, in both settings' folders."""
    load(browser, report / "report.html")
    links = set(browser.execute_script("return Array.from(document.querySelectorAll('a')).map(a => a.getAttribute('href'))"))
    for case in ("table1_case1", "table1_case2"):
        for page in (f"{case}/animation.html", f"{case}/default/animation.html"):
            assert (report / page).exists()
            assert page in links


def test_animation_page_fits_and_is_drawn(browser, case2_page, tmp_path):
    _, path = case2_page
    load(browser, path)
    assert javascript_errors(browser) == []
    assert_fits(browser)
    assert_not_blank(browser, tmp_path / "animation.png")


def test_slider_moves_the_vehicles_as_the_trajectories_say(browser, case2_page):
    outcome, path = case2_page
    load(browser, path)
    readings = []
    for frame in (animation.FRAMES // 4, animation.FRAMES // 2):
        set_frame(browser, frame)
        readings.append(markers(browser))
    (t1, first), (t2, second) = readings
    assert t2 > t1
    moved = 0
    for tr in outcome.trajectories:
        for t, reading in ((t1, first), (t2, second)):
            if not tr.exists(np.array([t]))[0]:
                assert reading[tr.name] is None
                continue
            np.testing.assert_allclose(reading[tr.name], tr.poly_positions(np.array([t]), ("x", "y"))[:, 0], atol=2e-3)
        if first[tr.name] and second[tr.name]:
            moved += np.hypot(*np.subtract(second[tr.name], first[tr.name])) > 1.0
    assert moved == len(outcome.trajectories)
    assert javascript_errors(browser) == []


def test_play_and_pause(browser, case2_page):
    _, path = case2_page
    load(browser, path)
    button = browser.find_element("id", "play")
    button.click()
    wait_until(browser, lambda b: b.execute_script(f"return {FRAME_NOW}") > 0)
    button.click()
    frame = browser.execute_script(f"return {FRAME_NOW}")
    assert frame > 0 and button.text == "Play"
    assert after_animation_frames(browser, 10) == frame


def test_fifty_vehicles_play_smoothly(browser, tmp_path):
    """Drawing time per frame at 50 vehicles, from the middle of the encounter (straight-line
    guesses: the page is the same as for a solution, and they take no solve). The time between
    frames is the browser's to schedule and grows on a loaded machine, so the page's own drawing
    time is what is bounded."""
    scenario = build("crossing", n=50, seed=0)
    path = animation.write_animation(scenario, initial_guesses(scenario), tmp_path)
    load(browser, path)
    set_frame(browser, animation.FRAMES // 3)
    browser.execute_script("window.animationStats.render.length = 0")
    browser.find_element("id", "play").click()
    wait_until(browser, lambda b: b.execute_script("return window.animationStats.render.length") >= 30)
    render = browser.execute_script("return window.animationStats.render")
    assert statistics.median(render) < FRAME_BUDGET_MS   # the page's own work per frame, whatever the load
    assert javascript_errors(browser) == []


def test_sweep_report_fits_and_is_drawn(browser, tmp_path):
    """The sweep report of a small sweep on a local cluster: no errors, fits 1280 px, plots drawn."""
    from modelgen.sweep import run_sweep

    spec = tmp_path / "sweep.toml"
    spec.write_text('[generator]\nkind = "random"\nseeds = [11, 14, 23]\n')
    summary = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    load(browser, Path(summary.files["report"]))
    assert javascript_errors(browser) == []
    assert browser.execute_script("return document.querySelectorAll('img').length") >= 2   # times, separation
    assert_fits(browser)
    assert_not_blank(browser, tmp_path / "sweep.png")


def test_fifty_vehicles_fill_the_map_and_close_pairs_keep_their_names_apart(browser, tmp_path):
    """Crossing traffic of 50 from straight lines (many close pairs, no solve), names on: the map
    fills its panel, the map and the chart fit the window together, the names of each close pair do not
    overlap, and the chart's cursor shows only where the chart's line is."""
    scenario = build("crossing", n=50, seed=0)
    trajs = initial_guesses(scenario)
    data = animation.frame_data(scenario, trajs)
    path = animation.write_animation(scenario, trajs, tmp_path)
    load(browser, path)
    browser.find_element("id", "show-labels").click()
    stage, drawn, inner, chart_bottom = browser.execute_script("""
        const box = (e) => { const r = e.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; };
        return [box(document.querySelector('.stage')), box(document.querySelector('#backdrop .paths')),
                window.innerHeight, document.querySelector('.chart-stage').getBoundingClientRect().bottom];""")
    assert drawn[2] >= 0.85 * stage[2] and drawn[3] >= 0.85 * stage[3]
    assert chart_bottom <= inner + 1 and stage[3] > 0.6 * inner  # the map and the chart in view at once
    frames = [frame for frame, pairs in enumerate(data.close) if pairs]
    assert len(frames) > 10
    for frame in frames[:: max(1, len(frames) // 12)]:
        set_frame(browser, frame)
        boxes = browser.execute_script("""
            return Array.from(document.querySelectorAll('#scene .label')).map(label => {
                const r = label.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; });""")
        for a, b in data.close[frame]:
            (l1, t1, r1, b1), (l2, t2, r2, b2) = boxes[a], boxes[b]
            assert r1 <= l2 or r2 <= l1 or b1 <= t2 or b2 <= t1, (frame, trajs[a].name, trajs[b].name)
    for frame in (0, int(np.flatnonzero(np.isfinite(data.ratio))[0]), animation.FRAMES - 1):
        set_frame(browser, frame)
        shown = browser.execute_script("return document.getElementById('cursor').getAttribute('visibility')")
        assert shown == ("visible" if np.isfinite(data.ratio[frame]) else "hidden")
    assert javascript_errors(browser) == []
    set_frame(browser, frames[len(frames) // 2])
    assert_not_blank(browser, tmp_path / "fifty.png")
