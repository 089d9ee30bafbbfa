"""The writer's fast paths give the same file as its general ones: families written by token
position against the token stream, Jacobian entries sorted in place against a per-entry reference,
and file writes on a thread of their own in order, with their errors raised in the caller."""
from __future__ import annotations

import io
from collections import defaultdict

import numpy as np
import pytest

import modelgen as mg
from modelgen.nl import layout as nl_layout
from modelgen.nl import tokens
from modelgen.nl import writer as nl_writer
from modelgen.nl.background import BackgroundWriter
from nl_test_models import grouped_functions, network_flow

ROWS = 300  # more instances than the writer's minimum for writing by position


def uniform_families() -> mg.Model:
    """Families whose instances all have the same tokens: sums over an axis, constants that vary
    and that do not, unary and binary functions, and a linear family."""
    m = mg.Model("uniform")
    x = m.var("x", (ROWS, 3), lb=-1, ub=1, init=0.25)
    z = m.var("z", ROWS, lb=0.5, ub=2, init=1.0)
    weights = np.linspace(0.5, 2.0, ROWS)
    m.subject_to("sums", mg.sum(x ** 2, axis=1) + weights * mg.sin(z) <= 4)
    m.subject_to("same", 3.0 * mg.exp(x[:, 0]) * z - mg.log(z) / 2 >= -10)
    m.subject_to("pairs", x[:, 0] * x[:, 1] + x[:, 1] * x[:, 2] + x[:, 2] * x[:, 0] == weights / 10)
    m.subject_to("linear", x[:, 0] - 2 * x[:, 1] + z <= 3)
    m.minimize(mg.sum(z ** 2) + mg.sum(x[:, 2]))
    return m


def models() -> list[mg.Model]:
    return [uniform_families(), grouped_functions(), network_flow()[0]]


@pytest.mark.parametrize("binary", [False, True], ids=["text", "binary"])
@pytest.mark.parametrize("index", range(3), ids=["uniform", "grouped", "network"])
def test_writing_by_position_gives_the_stream_bytes(tmp_path, monkeypatch, binary, index):
    model = models()[index]
    mg.write_nl(model, tmp_path / "columns", binary=binary, names=False)
    monkeypatch.setattr(nl_writer, "_uniform_columns", lambda family, elements: None)
    mg.write_nl(model, tmp_path / "stream", binary=binary, names=False)
    assert (tmp_path / "columns.nl").read_bytes() == (tmp_path / "stream.nl").read_bytes()


def test_uniform_families_are_written_by_position_and_ragged_ones_are_not():
    model = uniform_families()
    lay = nl_layout.layout(model)
    elements = np.arange(ROWS)
    for _, body, _ in lay.families:
        if body.is_nonlinear:
            columns = tokens.family_plan(body.nonlinear, body.shape, lay.fixing).columns(elements)
            assert columns is not None
            assert sum(1 for c in columns if c.kind == tokens.VAR) > 0
    ragged = mg.Model("ragged")
    y = ragged.var("y", 7, lb=0, ub=1)
    ragged.subject_to("groups", mg.sum(y ** 2, by=np.array([0, 0, 1, 1, 1, 2, 2]), size=3) <= 1)
    body = ragged.constraints["groups"].body
    plan = tokens.family_plan(body.nonlinear, body.shape)
    assert plan.columns(np.arange(3)) is None
    assert plan.columns(np.array([0, 2])) is not None   # groups of the same size


def _reference_rows(model: mg.Model, lay: nl_layout.Layout) -> list[dict[int, float]]:
    """Each .nl row's entries from the families' occurrences one by one: coefficients summed per
    column, zero linear terms dropped unless the variable is also in the nonlinear part."""
    rows = []
    for _, body, _ in lay.families:
        nonlinear = [nl_layout.occurrences(t, body.shape).reshape(body.size, -1) for t in body.nonlinear]
        for i in range(body.size):
            coefficients: dict[int, float] = defaultdict(float)
            for var, coef in zip(body.var[i], body.coef[i]):
                coefficients[int(lay.var_rank[var])] += coef
            inside = {int(lay.var_rank[v]) for part in nonlinear for v in part[i] if v >= 0}
            rows.append({c: v for c, v in sorted({**dict.fromkeys(inside, 0.0), **coefficients}.items())
                         if v != 0 or c in inside})
    return rows


def test_jacobian_entries_match_a_per_entry_reference():
    rng = np.random.default_rng(3)
    m = mg.Model("entries")
    x = m.var("x", 40, lb=-1, ub=1, init=0.5)
    a, b = rng.integers(0, 40, 500), rng.integers(0, 40, 500)
    m.subject_to("random_pairs", x[a] * x[b] + x[b] - x[a] >= -3)      # rows in different orders
    m.subject_to("stencil", x[2:] - 2 * x[1:-1] + x[:-2] + x[1:-1] ** 2 == 0)   # one order sorts all
    w = m.var("w", 200, lb=-1, ub=1, init=0.5)
    left = np.arange(1, 199)
    right = np.where(left < 150, left + 1, left - 1)   # one order sorts the first rows, not the last
    m.subject_to("mostly_sorted", w[left] ** 2 + 3 * w[right] * w[left] >= -2)
    m.subject_to("repeats", x[a] + x[a] - 2 * x[b] + x[b] ** 3 <= 1)  # repeated and cancelling columns
    m.subject_to("zero", 0 * x[:-1] + x[1:] >= -1)                     # zero coefficients dropped
    m.minimize(mg.sum(x ** 2))
    lay = nl_layout.layout(m)
    entries = lay.jacobian
    ours = [dict(zip(entries.cols[entries.indptr[r]:entries.indptr[r + 1]].tolist(),
                     entries.vals[entries.indptr[r]:entries.indptr[r + 1]].tolist()))
            for r in range(len(entries.indptr) - 1)]
    reference = _reference_rows(m, lay)
    assert len(ours) == len(reference) == m.n_cons
    for row, (got, want) in enumerate(zip(ours, reference)):
        assert list(got) == sorted(got), row
        assert got == pytest.approx(want), row


class _Failing(io.BytesIO):
    name = "model.nl"

    def write(self, block: bytes) -> int:
        if b"bad" in block:
            raise OSError(28, "No space left on device")
        return super().write(block)


def test_background_writes_keep_their_order():
    out = io.BytesIO()
    with BackgroundWriter(out) as sink:
        for k in range(200):
            sink.write(f"{k}\n".encode())
    assert out.getvalue() == b"".join(f"{k}\n".encode() for k in range(200))


def test_a_failed_background_write_is_raised_in_the_caller_naming_the_file():
    with pytest.raises(OSError, match="model.nl.*No space left"):
        with BackgroundWriter(_Failing()) as sink:
            sink.write(b"good\n")
            sink.write(b"bad\n")


def test_an_error_in_the_caller_is_not_masked_by_the_writer():
    with pytest.raises(ValueError, match="formatting"):
        with BackgroundWriter(_Failing()) as sink:
            sink.write(b"bad\n")
            raise ValueError("formatting failed")
