"""Fixtures for the C++ driver tests: the driver binary (built by solver_bin/setup.sh) and the corpus
manifest.  Helpers live in sb_common.py."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from sb_common import CORPUS, SOLVER_DIR  # noqa: E402


@pytest.fixture(scope="session")
def driver() -> Path:
    r = subprocess.run(["bash", str(SOLVER_DIR / "setup.sh")], capture_output=True, text=True, timeout=900)
    if r.returncode != 0:
        pytest.fail(f"solver_bin/setup.sh failed:\n{r.stdout}\n{r.stderr}")
    exe = SOLVER_DIR / "bin" / "ipopt"
    assert exe.is_file()
    return exe


@pytest.fixture(scope="session")
def manifest() -> dict:
    if not CORPUS.is_dir():
        pytest.skip("corpus not found")
    return json.loads((CORPUS / "MANIFEST.json").read_text())




def _sol_files() -> set[Path]:
    from sb_common import FIXTURES
    found = set(FIXTURES.glob("*.sol"))
    if CORPUS.is_dir():
        found |= set(CORPUS.rglob("*.sol"))
    return found


@pytest.fixture(scope="session", autouse=True)
def no_sol_files_left_in_corpus_or_fixtures():
    """Tests run the driver on copies: nothing may write into the shared corpus or the fixtures."""
    before = _sol_files()
    yield
    new = _sol_files() - before
    assert not new, f"tests wrote .sol files beside shared inputs: {sorted(map(str, new))[:5]}"
