"""End to end with the real driver: a small crossing-traffic instance through `modelgen solve`."""
import json
from pathlib import Path

import pytest

from modelgen import cli
from modelgen.scenarios.generators import crossing

IPOPT = Path(__file__).resolve().parents[2] / "solver_bin" / "bin" / "ipopt"


@pytest.mark.skipif(not IPOPT.exists(), reason="solver_bin/bin/ipopt not built (bash solver_bin/setup.sh)")
def test_small_crossing_instance_solves(tmp_path, capsys):
    raw = crossing(3, 0)
    path = tmp_path / "traffic.json"
    path.write_text(json.dumps(raw))
    out = tmp_path / "out"
    code = cli.main(["solve", str(path), "--out", str(out), "--no-plots"])
    capsys.readouterr()
    result = json.loads((out / "results.json").read_text())
    assert code == 0 and result["status"] == "solved"
    assert result["scenario"] == "crossing_3_s0"
    assert result["min_separation_ratio"] >= 0.99
    assert set(result["finishing_times"]) == {"a1", "a2", "a3"}
