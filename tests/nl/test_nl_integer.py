"""Integer and binary variables: declaration, AMPL's variable order and header line 7, reading back, listing."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import modelgen as mg
from modelgen.nl.listing import listing
from nl_test_models import ex1222, geartrain


def header_numbers(path, line: int) -> list[int]:
    """The numbers of header line ``line`` (1-based) of a written file."""
    return [int(w) for w in path.read_bytes().split(b"\n")[line - 1].split(b"#")[0].split()]


def every_group() -> tuple[mg.Model, dict[str, list[int]]]:
    """One variable in each of AMPL's nine groups, declared out of order; the expected .nl order."""
    m = mg.Model("groups")
    lin_b = m.var("lin_b", binary=True)
    lin_i = m.var("lin_i", lb=-3, ub=7, integer=True)
    lin_c = m.var("lin_c", lb=0, ub=4)
    obj_i = m.var("obj_i", lb=0, ub=3, integer=True)
    obj_c = m.var("obj_c", lb=-1, ub=1)
    con_i = m.var("con_i", lb=1, ub=5, integer=True)
    con_c = m.var("con_c", lb=0, ub=2)
    both_i = m.var("both_i", lb=0, ub=1, integer=True)  # an integer with bounds 0..1 is binary, nonlinear here
    both_c = m.var("both_c", lb=-2, ub=2)
    m.minimize(both_c ** 2 + both_i * both_c + obj_c ** 2 + mg.exp(obj_i) + lin_c + lin_b + lin_i)
    m.subject_to("nl", con_c * con_i + mg.sin(both_c) + both_i ** 2 <= 4)
    m.subject_to("lin", lin_b + lin_i + lin_c + con_c >= 0)
    order = ["both_c", "both_i", "con_c", "con_i", "obj_c", "obj_i", "lin_c", "lin_b", "lin_i"]
    return m, {"order": order, "line5": [4, 6, 2], "line7": [1, 1, 1, 1, 1]}


def test_integer_and_binary_declarations():
    m = mg.Model()
    b = m.var("b", 3, binary=True)
    t = m.var("t", 2, lb=0.5, binary=True)
    i = m.var("i", (2, 2), lb=-4, ub=4, integer=True)
    x = m.var("x", 2)
    np.testing.assert_array_equal(b.lb, 0)
    np.testing.assert_array_equal(b.ub, 1)
    np.testing.assert_array_equal(t.lb, 0.5)
    assert b.integer and t.integer and i.integer and not x.integer
    np.testing.assert_array_equal(m.flat_integer(), [True] * 9 + [False] * 2)
    assert "integer" in repr(i)
    with pytest.raises(mg.ModelError, match="lower bound exceeds"):
        m.var("bad", lb=2, binary=True)
    assert mg.Model().flat_integer().shape == (0,)


@pytest.mark.parametrize("binary", [False, True])
def test_variables_follow_ampl_order_and_header_counts(tmp_path, binary):
    """Gay, *Hooking Your Solver to AMPL*, Tables 3-4: each nonlinear group ends with its integers
    (counted in line 7 as nlvbi, nlvci, nlvoi); the linear ones are continuous, binary (nbv), integer (niv)."""
    model, expected = every_group()
    nlmap = mg.write_nl(model, tmp_path / "groups", binary=binary)
    names = list(model.variables)
    assert [names[j] for j in nlmap.var_perm] == expected["order"]
    assert header_numbers(nlmap.nl_path, 5) == expected["line5"]
    assert header_numbers(nlmap.nl_path, 7) == expected["line7"]
    p = mg.read_nl(nlmap.nl_path)
    assert [p.header[k] for k in ("nbv", "niv", "nlvbi", "nlvci", "nlvoi")] == expected["line7"]
    np.testing.assert_array_equal(p.var_integer, model.flat_integer()[nlmap.var_perm])
    assert [expected["order"][j] for j in np.flatnonzero(p.var_binary)] == ["both_i", "lin_b"]
    lb, ub, _ = model.flat_bounds()
    np.testing.assert_array_equal(p.var_lb, lb[nlmap.var_perm])
    np.testing.assert_array_equal(p.var_ub, ub[nlmap.var_perm])


# Headers written by AMPL itself. ex1222 (MINLPLib): x0 nonlinear in both, x1 linear, b linear binary.
# geartrain (quoted in MathOptInterface's src/FileFormats/NL/README.md): four integers nonlinear in the
# objective only, no constraints.
AMPL_HEADERS = {
    "ex1222": {2: [3, 3, 1, 0, 0], 3: [1, 1], 5: [1, 1, 1], 7: [1, 0, 0, 0, 0], 8: [6, 2]},
    "geartrain": {2: [4, 0, 1, 0, 0], 3: [0, 1], 5: [0, 4, 0], 7: [0, 0, 0, 0, 4], 8: [0, 4]},
}


@pytest.mark.parametrize("make", [ex1222, geartrain])
def test_header_counts_match_ampl(tmp_path, make):
    model = make()
    path = mg.write_nl(model, tmp_path / model.name).nl_path
    for line, numbers in AMPL_HEADERS[model.name].items():
        assert header_numbers(path, line) == numbers, f"header line {line}"


def test_ex1222_keeps_ampl_column_order(tmp_path):
    nlmap = mg.write_nl(ex1222(), tmp_path / "ex1222")
    np.testing.assert_array_equal(nlmap.var_perm, [0, 1, 2])
    assert mg.read_nl(nlmap.nl_path).var_binary.tolist() == [False, False, True]


def test_listing_and_show_name_integer_variables(tmp_path, capsys):
    model, _ = every_group()
    path = mg.write_nl(model, tmp_path / "groups").nl_path
    text = listing(mg.read_nl(path))
    assert "# discrete     5 integer (2 binary): linear binary 1, linear integer 1, nonlinear in both 1" in text
    assert "-3 <= lin_i <= 7;  # integer" in text
    assert "0 <= lin_b <= 1;  # binary" in text
    assert "0 <= both_i <= 1;  # binary" in text
    assert "0 <= lin_c <= 4;\n" in text
    from modelgen.cli import main
    assert main(["show", str(path)]) == 0
    assert "1 <= con_i <= 5;  # integer" in capsys.readouterr().out


def test_readme_discrete_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", (Path(__file__).resolve().parents[2] / "README.md").read_text(), flags=re.S)
    discrete = next(b for b in blocks if "binary=True" in b)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(blocks[0] + discrete + 'nlmap = mg.write_nl(m, "run/hs071")\n', scope)
    p = mg.read_nl(tmp_path / "run" / "hs071.nl")
    assert (p.header["nbv"], p.header["niv"]) == (3, 2)
    assert p.suffix("priority").values.tolist() == [3, 2, 1]
    np.testing.assert_array_equal(p.suffix("scaling", "con").dense(p.n_cons), [0, 0, 0.5, 2.0, 0])
