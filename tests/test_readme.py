"""The README's Python example runs as printed and writes what it says."""
from __future__ import annotations

import re
from pathlib import Path

import modelgen as mg

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example_runs(tmp_path, monkeypatch):
    code = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)[0]
    assert len(code.strip().splitlines()) <= 12
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(README), "exec"), {})
    problem = mg.read_nl(tmp_path / "run" / "hs071.nl")
    assert (problem.n_vars, problem.n_cons) == (4, 4)
    assert (tmp_path / "run" / "hs071.row").read_text().split() == ["product", "sphere", "box[0]", "box[1]", "obj"]
