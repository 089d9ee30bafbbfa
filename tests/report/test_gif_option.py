"""`modelgen solve --gif` writes animation.gif beside animation.html through the pipeline."""
import json

import pytest
from PIL import Image

from modelgen import cli, solvers
from modelgen.errors import SolverNotFoundError

try:
    solvers.find_solver()
except SolverNotFoundError:
    pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)", allow_module_level=True)


def test_solve_with_gif_writes_both_animations(tmp_path):
    out = tmp_path / "case1"
    assert cli.main(["solve", "table1_case1", "--out", str(out), "--gif"]) == 0
    files = json.loads((out / "results.json").read_text())["files"]
    assert files["animation"].endswith("animation.html") and files["gif"].endswith("animation.gif")
    with Image.open(files["gif"]) as gif:
        assert gif.n_frames > 100 and gif.size[0] >= 640
