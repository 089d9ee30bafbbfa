"""Shared test fixtures: the AMPL-written corpus beside the project (``../shared/nl-corpus``)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO.parent / "shared" / "nl-corpus"


@pytest.fixture(scope="session")
def corpus() -> Path:
    """The corpus folder; tests that need it are skipped only where a clone lacks it."""
    if not (CORPUS / "MANIFEST.json").exists():
        pytest.skip("corpus not found")
    return CORPUS


@pytest.fixture(scope="session")
def manifest(corpus: Path) -> dict:
    return json.loads((corpus / "MANIFEST.json").read_text())
