"""Every AMPL-written file of ../shared/nl-corpus reads, evaluates to the manifest's start values, and lists."""
from __future__ import annotations

import json

import numpy as np
import pytest

import modelgen as mg
from modelgen.cli import main
from conftest import CORPUS

ENTRIES = json.loads((CORPUS / "MANIFEST.json").read_text())["files"] if (CORPUS / "MANIFEST.json").exists() else []
IDS = [f"{e['dir']}/{e['name']}" for e in ENTRIES]


def _reference(entry: dict) -> tuple[float | None, list | None]:
    ref = entry.get("independent_eval") or {}
    cas = entry.get("casadi") or {}
    return ref.get("f_x0", cas.get("f_x0")), ref.get("g_x0", cas.get("g_x0"))


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_reads_and_evaluates(corpus, entry):
    p = mg.read_nl(corpus / entry["dir"] / entry["name"])
    assert (p.n_vars, p.n_cons, p.n_objs) == (entry["n_vars"], entry["n_cons"], entry["n_objs"])
    assert (p.header["n_ranges"], p.header["n_eqns"]) == (entry["n_ranges"], entry["n_eqns"])
    assert [p.header["nlvc"], p.header["nlvo"], p.header["nlvb"]] == entry["nonlinear_vars_cons_objs_both"]
    assert (p.header["nzc"], p.header["nzo"]) == (entry["nonzeros_jacobian"], entry["nonzeros_gradient"])
    assert len(p.defined) == entry["n_V_segments"]
    assert p.binary == (entry["format"] == "binary")
    f0, g0 = _reference(entry)
    assert f0 is not None, "the manifest gives f(x0) for every file"
    if p.n_objs:
        assert mg.evaluate_objective(p, p.x0) == pytest.approx(f0, rel=1e-10, abs=1e-10)
    if g0 is not None:
        np.testing.assert_allclose(mg.evaluate_constraints(p, p.x0), np.asarray(g0, dtype=float), rtol=1e-10, atol=1e-10)


def test_every_file_has_a_reference(corpus):
    on_disk = {str(p.relative_to(corpus)) for p in corpus.rglob("*.nl")}
    assert on_disk == {f"{e['dir']}/{e['name']}".removeprefix("./") for e in ENTRIES}
    assert all(_reference(e)[0] is not None for e in ENTRIES)


@pytest.mark.parametrize("entry", ENTRIES, ids=IDS)
def test_show_lists_every_file(corpus, entry, capsys):
    path = corpus / entry["dir"] / entry["name"]
    assert main(["show", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"variables    {entry['n_vars']}:" in out
    assert f"constraints  {entry['n_cons']}:" in out
    if entry["n_cons"]:
        assert "subject to" in out


def test_show_uses_row_and_col_names(corpus, capsys):
    assert main(["show", str(corpus / "small5.ampl.nl")]) == 0
    out = capsys.readouterr().out
    assert "CON1:" in out and "OBJ:" in out and "x" in out
    assert "from .row/.col files" in out
