"""The Python .nl reader: rarer operators, and bad input reported as NLFormatError naming file and place."""
from __future__ import annotations

import numpy as np
import pytest

import modelgen as mg
from modelgen.nl.listing import listing
from nl_test_models import every_function

HEADER = """g3 1 1 0
 1 1 1 0 0
 1 0
 0 0
 1 0 0
 0 0 0 1
 0 0 0 0 0
 1 0
 0 0
 0 0 0 0 0
"""


def _file(tmp_path, body: str, header: str = HEADER):
    path = tmp_path / "hand.nl"
    path.write_text(header + body)
    return path


def test_ampl_internal_power_operators(tmp_path):
    body = "C0\no0\no0\no76\nv0\nn3\no77\nv0\no78\nn2\nv0\nO0 0\nn0\nr\n3\nb\n3\nk0\nJ0 1\n0 0\n"
    p = mg.read_nl(_file(tmp_path, body))
    assert mg.evaluate_constraints(p, np.array([1.5]))[0] == pytest.approx(1.5 ** 3 + 1.5 ** 2 + 2 ** 1.5)
    assert "x0^3 + x0^2 + 2^x0" in listing(p)


@pytest.mark.parametrize("body,problem", [
    ("C0\no999\nv0\nO0 0\nn0\n", "line 12: unsupported operator o999"),
    ("C0\no20\nv0\nv0\nO0 0\nn0\n", "unsupported operator o20 (or)"),
    ("C0\nv0\nO0 0\nn0\nr\n3\nb\n3\nk0\nJ0 2\n0 1\n", "unexpected end of file"),
    ("C0\nv0\nO0 0\nn0\nr\n3\nb\n3\nk0\nJ0 1\n0 1\nJ0 1\n0 1\n", "line 22: a second J segment for row 0"),
    ("C0\nv0\nO0 0\nn0\nr\n3\nb\n3\nk0\n", "header announces 1 Jacobian nonzeros, the J segments hold 0"),
    ("O0 0\nn0\nr\n3\nb\n3\nk0\nJ0 1\n0 1\n", "no C segment for constraint 0"),
    ("C0\nv7\nO0 0\nn0\nr\n3\nb\n3\nk0\nJ0 1\n0 1\n", "line 12: variable index 7 out of range 0..0"),
    ("C0\nvx\nO0 0\nn0\nr\n3\nb\n3\nk0\nJ0 1\n0 1\n", "bad variable 'x'"),
    ("C0\nv0\nO0 0\nnx1\nr\n3\nb\n3\nk0\nJ0 1\n0 1\n", "expected a number, found 'x1'"),
    ("C0\nv0\nO0 0\nn0\nr\n9 1\n", "unknown bound code 9"),
    ("C0\nv0\nO0 0\nn0\nr\n3\nb\n3\nk0\nJ0 1\n5 1\n", "variable index 5 out of range"),
    ("C0\nv0\nO0 0\nn0\nZ\n", "unknown segment key 'Z'"),
    ("C0\nf0 1\nv0\nO0 0\nn0\n", "imported functions are not supported"),
])
def test_bad_text_files(tmp_path, body, problem):
    path = _file(tmp_path, body)
    with pytest.raises(mg.NLFormatError) as error:
        mg.read_nl(path)
    assert str(path) in str(error.value) and problem in str(error.value)


def test_bad_headers(tmp_path):
    with pytest.raises(mg.NLFormatError, match="fewer than 10 lines"):
        mg.read_nl(_file(tmp_path, "", header="g3 1 1 0\n 1 1 1 0 0\n"))
    with pytest.raises(mg.NLFormatError, match="line 1: not an .nl file"):
        mg.read_nl(_file(tmp_path, "", header="x" + HEADER[1:]))
    with pytest.raises(mg.NLFormatError, match="line 2: expected integers"):
        mg.read_nl(_file(tmp_path, "", header=HEADER.replace(" 1 1 1 0 0", " 1 one 1 0 0")))
    with pytest.raises(mg.NLFormatError, match="open: No such file"):
        mg.read_nl(tmp_path / "missing.nl")


@pytest.mark.parametrize("binary", [False, True])
def test_every_truncation_is_a_clean_error(tmp_path, binary):
    path = mg.write_nl(every_function(), tmp_path / "full", binary=binary, names=False).nl_path
    data = path.read_bytes()
    cut = tmp_path / "cut.nl"
    for end in range(0, len(data) - 1, max(1, len(data) // 400)):
        cut.write_bytes(data[:end])
        with pytest.raises(mg.NLFormatError):
            mg.read_nl(cut)


def test_random_bytes_after_a_valid_header_are_a_clean_error(tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / "noise.nl"
    for trial in range(50):
        head = HEADER.replace("g3", "b3") if trial % 2 else HEADER
        path.write_bytes(head.encode() + rng.integers(0, 256, 200, dtype=np.uint8).tobytes())
        with pytest.raises(mg.NLFormatError):
            mg.read_nl(path)
