"""The JuMP benchmark examples of ``modelgen/examples/`` state the same problems as their Pyomo
versions in ``benchmarks/peer_models_pyomo.py``: both ``.nl`` files, read back by our reader, have
the same counts, the same objective and the same constraint violations at their start points, and
our driver takes both to the same optimum.
"""
from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import modelgen as mg
from modelgen.runner import BUNDLED_SOLVER
from modelgen.solvers import solve_nl

REPO = Path(__file__).resolve().parents[2]
OPF_DATA = REPO / ".." / "shared" / "peer-data" / "opf"
CASES = [("clnlbeam", 200), ("lqcp", 12), ("facility", 3), ("opf", 662)]

pytestmark = pytest.mark.skipif(importlib.util.find_spec("pyomo") is None,
                                reason="pyomo not installed (pip install -e '.[test,bench]')")


def write_both(model: str, size: int, folder: Path) -> tuple[Path, Path]:
    """Our example and the Pyomo version of ``model`` at ``size``, written into ``folder``."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    import peer_models_pyomo

    arguments = (OPF_DATA, size) if model == "opf" else (size,)
    ours = importlib.import_module(f"modelgen.examples.{model}").build(*arguments)
    mg.write_nl(ours, folder / "ours", names=False)
    getattr(peer_models_pyomo, model)(*arguments).write(str(folder / "pyomo.nl"), format="nl")
    return folder / "ours.nl", folder / "pyomo.nl"


def violations(problem: mg.NLProblem) -> np.ndarray:
    """How far each row is outside its bounds at the start point, sorted: blind to row order and sign."""
    values = mg.evaluate_constraints(problem, problem.x0)
    return np.sort(np.maximum(np.maximum(problem.con_lb - values, values - problem.con_ub), 0.0))


@pytest.mark.parametrize(("model", "size"), CASES, ids=[c[0] for c in CASES])
def test_same_problem_as_pyomo(model: str, size: int, tmp_path: Path) -> None:
    if model == "opf" and not (OPF_DATA / "IEEE662.bus").is_file():
        pytest.skip(f"OPF data not found in {OPF_DATA}")
    ours_path, pyomo_path = write_both(model, size, tmp_path)
    ours, pyomo = mg.read_nl(ours_path), mg.read_nl(pyomo_path)
    assert (ours.n_vars, ours.n_cons) == (pyomo.n_vars, pyomo.n_cons)
    assert mg.evaluate_objective(ours, ours.x0) == pytest.approx(mg.evaluate_objective(pyomo, pyomo.x0), rel=1e-10)
    np.testing.assert_allclose(violations(ours), violations(pyomo), rtol=1e-9, atol=1e-12)
    if not os.access(BUNDLED_SOLVER, os.X_OK):
        pytest.skip("solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)")
    ours_result, pyomo_result = (solve_nl(path, log=open(os.devnull, "w")) for path in (ours_path, pyomo_path))
    assert ours_result.status.word == pyomo_result.status.word == "solved"
    assert ours_result.objective == pytest.approx(pyomo_result.objective, rel=1e-8)


def test_opf_data_errors_name_the_file_and_line(tmp_path: Path) -> None:
    from modelgen.errors import ModelError
    from modelgen.examples import opf

    bus = "1 0 a 1 0 0 0 0 0 0 0 0 0 0 0 0 1\n2 3 b 1 0 0 0 0 0 0 0 0 0 0 0 0 1\n"
    (tmp_path / "IEEE2.bus").write_text(bus)
    (tmp_path / "IEEE2.branch").write_text("1 1 2 0 0.01 0.1 0 1 0 0 0 0 0\n2 1 9 0 0.01 0.1 0 1 0 0 0 0 0\n")
    with pytest.raises(ModelError, match=r"IEEE2\.branch: line 2: no bus 9 in .*IEEE2\.bus"):
        opf.build(tmp_path, buses=2)
    (tmp_path / "IEEE2.bus").write_text(bus.replace(" 0 0 0 0 1\n2", " 0 0 x 0 1\n2"))
    with pytest.raises(ModelError, match=r"IEEE2\.bus: .*x"):
        opf.build(tmp_path, buses=2)
