"""The .sol reader on hand-made files: text and binary layouts, suffixes, AMPL's quirks, damaged files."""

import struct

import numpy as np
import pytest

from modelgen.errors import SolFormatError
from modelgen.sol import SolFile, Suffix, parse_sol, read_sol, write_sol

IPOPT_LIKE = """\
Ipopt 3.11.9: Optimal Solution Found

Options
3
1
1
0
2
2
4
4
-0.55229366
0.16146856
1
4.7429996
3.8211499
1.3794082
objno 0 0
suffix 4 4 13 0 0
ipopt_zU_out
0 -1.1e-09
1 -5.3e-10
2 -6.9e-10
3 -1.9e-09
suffix 4 2 13 0 0
ipopt_zL_out
0 1.0878720
3 2.4e-09
"""


def test_text_sol_like_ipopts():
    sol = parse_sol(IPOPT_LIKE.encode())
    assert sol.message == "Ipopt 3.11.9: Optimal Solution Found"
    assert sol.options == [1, 1, 0]
    assert (sol.n_cons, sol.n_duals, sol.n_vars, sol.n_primals) == (2, 2, 4, 4)
    np.testing.assert_array_equal(sol.duals, [-0.55229366, 0.16146856])
    np.testing.assert_array_equal(sol.primals, [1, 4.7429996, 3.8211499, 1.3794082])
    assert (sol.objno, sol.solve_result_num) == (0, 0)
    assert sol.vbtol is None and not sol.binary
    z_lower = sol.suffix("ipopt_zL_out")
    assert z_lower.target == "var" and z_lower.real
    np.testing.assert_array_equal(z_lower.dense(4), [1.087872, 0, 0, 2.4e-09])
    assert sol.suffix("ipopt_zU_out").index.tolist() == [0, 1, 2, 3]
    assert sol.suffix("ipopt_zL_out", "con") is None


SUFFIX_KINDS = """\
Knitro: Locally optimal solution.
 
second message line

Options
3
1
1
0
3
3
2
2
1
0
-2
0.5
0.25
objno 0 102
suffix 0 2 8 0 0
sstatus
0 1
1 3
suffix 1 1 8 54 3
sstatus
0\tnone
1\tbas\tbasic
2\tsup\tsuperbasic
2 2
suffix 6 1 7 0 0
relgap
0 1e-06
suffix 7 1 9 0 0
numiters
0 12
"""


def test_text_suffixes_on_every_target_with_table_and_blank_message_line():
    sol = parse_sol(SUFFIX_KINDS.encode())
    assert sol.message == "Knitro: Locally optimal solution.\n\nsecond message line"
    assert sol.solve_result_num == 102
    var_status = sol.suffix("sstatus", "var")
    assert not var_status.real and var_status.values.dtype == np.int64
    np.testing.assert_array_equal(var_status.dense(2), [1, 3])
    con_status = sol.suffix("sstatus", "con")
    assert con_status.table == "0\tnone\n1\tbas\tbasic\n2\tsup\tsuperbasic"
    np.testing.assert_array_equal(con_status.dense(3), [0, 0, 2])
    assert sol.suffix("relgap", "obj").values.tolist() == [1e-06]
    assert sol.suffix("numiters", "problem").values.tolist() == [12]


VBTOL = """\
CPLEX 12.6: optimal solution

Options
5
1
3
0
1
0
2
2
1e-05
1.5
-Infinity
objno 0 0
"""


def test_text_vbtol_quirk_count_written_two_too_high():
    sol = parse_sol(VBTOL.encode())
    assert sol.options == [1, 3, 0]
    assert sol.vbtol == 1e-05
    assert (sol.n_cons, sol.n_duals, sol.n_vars, sol.n_primals) == (1, 0, 2, 2)
    assert sol.duals.size == 0
    assert sol.primals[0] == 1.5 and sol.primals[1] == -np.inf


def test_text_with_leading_empty_line_and_no_values_returned():
    sol = parse_sol(b"\n Couenne (stub.nl): Infeasible\n\nOptions\n3\n0\n1\n0\n140\n0\n110\n0\nobjno 0 220\n")
    assert sol.message == " Couenne (stub.nl): Infeasible"
    assert (sol.n_cons, sol.n_duals, sol.n_vars, sol.n_primals) == (140, 0, 110, 0)
    assert sol.duals.size == sol.primals.size == 0 and sol.solve_result_num == 220


def test_text_without_objno_line_or_with_objno_only():
    base = "msg\n\nOptions\n3\n1\n1\n0\n0\n0\n1\n1\n2.5\n"
    sol = parse_sol(base.encode())
    assert (sol.objno, sol.solve_result_num) == (None, None)
    sol = parse_sol((base + "objno 1\n").encode())
    assert (sol.objno, sol.solve_result_num) == (1, None)


def test_text_empty_message_crlf_and_trailer_kept():
    text = "\r\nOptions\r\n3\r\n1\r\n1\r\n0\r\n0\r\n0\r\n1\r\n1\r\nNaN\r\nobjno 0 500\r\nkestrel_output 1\r\n"
    sol = parse_sol(text.encode())
    assert sol.message == ""
    assert np.isnan(sol.primals[0]) and sol.solve_result_num == 500
    assert sol.trailer == "kestrel_output 1\n"


def _record(payload: bytes, order: str = "<") -> bytes:
    mark = struct.pack(order + "i", len(payload))
    return mark + payload + mark


def _hand_binary(order: str) -> bytes:
    """The byte layout of the AMPL Solver Library's binary .sol, built by hand with struct."""
    def i(*values: int) -> bytes:
        return struct.pack(f"{order}{len(values)}i", *values)

    def d(*values: float) -> bytes:
        return struct.pack(f"{order}{len(values)}d", *values)

    options = b"Options" + i(5, 1, 3, 0, 2, 2, 3, 3)
    mark = struct.pack(order + "i", len(options))  # the count leaves out vbtol's 8 bytes
    name = b"ipopt_zL_out\0"
    suffix = b"\nSuffix\n" + i(4, 2, len(name), 0) + name + i(0) + d(0.5) + i(2) + d(-0.25)
    int_name = b"sstatus\0"
    table = b"0 none\n1 bas\0"
    int_suffix = b"\nSuffix\n" + i(1, 1, len(int_name), len(table)) + int_name + table + i(1, 4)
    return b"".join([
        _record(b"binary", order), _record(b"Ipopt: Optimal Solution Found", order), _record(b"", order),
        mark + options + d(1e-6) + mark,
        _record(d(1.0, -2.0), order), _record(d(3.0, 4.0, 5.0), order),
        _record(i(0, 0), order), _record(suffix, order), _record(int_suffix, order),
    ])


@pytest.mark.parametrize("order", ["<", ">"])
def test_binary_layout_by_hand(tmp_path, order):
    path = tmp_path / "hand.sol"
    path.write_bytes(_hand_binary(order))
    sol = read_sol(path)
    assert sol.binary
    assert sol.message == "Ipopt: Optimal Solution Found"
    assert sol.options == [1, 3, 0] and sol.vbtol == 1e-6
    np.testing.assert_array_equal(sol.duals, [1.0, -2.0])
    np.testing.assert_array_equal(sol.primals, [3.0, 4.0, 5.0])
    assert (sol.objno, sol.solve_result_num) == (0, 0)
    np.testing.assert_array_equal(sol.suffix("ipopt_zL_out").dense(3), [0.5, 0, -0.25])
    status = sol.suffix("sstatus", "con")
    assert status.table == "0 none\n1 bas" and status.dense(2).tolist() == [0, 4]


def _sample() -> SolFile:
    suffixes = {
        ("var", "zL"): Suffix("zL", 4, np.array([1]), np.array([0.125])),
        ("con", "sstatus"): Suffix("sstatus", 1, np.array([0, 2]), np.array([1, 3]), "0\tnone\n1\tbas"),
        ("problem", "iters"): Suffix("iters", 3, np.array([0]), np.array([7])),
    }
    return SolFile("solver: done\n\nsecond line", [1, 1, 0], 3, 3, 2, 2, np.array([0.1, -1e300, 5e-324]),
                   np.array([np.inf, 1 / 3]), 0, 401, suffixes)


@pytest.mark.parametrize("binary", [False, True])
def test_write_read_round_trip_is_exact(tmp_path, binary):
    original = _sample()
    back = read_sol(write_sol(tmp_path / "rt.sol", original, binary=binary))
    assert back.binary == binary
    assert back.message == original.message and back.options == original.options
    np.testing.assert_array_equal(back.duals, original.duals)
    np.testing.assert_array_equal(back.primals, original.primals)
    assert (back.objno, back.solve_result_num) == (0, 401)
    assert back.suffixes.keys() == original.suffixes.keys()
    for key, suffix in original.suffixes.items():
        np.testing.assert_array_equal(back.suffixes[key].values, suffix.values)
        assert back.suffixes[key].table == suffix.table


def test_binary_big_endian_writer_round_trip(tmp_path):
    back = read_sol(write_sol(tmp_path / "be.sol", _sample(), binary=True, byteorder=">"))
    np.testing.assert_array_equal(back.primals, [np.inf, 1 / 3])


def _error(text: str | bytes) -> str:
    with pytest.raises(SolFormatError) as info:
        parse_sol(text.encode() if isinstance(text, str) else text, "bad.sol")
    return str(info.value)


GOOD_HEAD = "msg\n\nOptions\n3\n1\n1\n0\n2\n2\n2\n2\n"


def test_truncated_text_names_file_line_and_problem():
    message = _error(GOOD_HEAD + "1\n2\n3\n")
    assert message.startswith("bad.sol: line 15:") and "1 of 2 primal values" in message and "truncated" in message


def test_bad_number_names_its_line():
    assert _error(GOOD_HEAD + "1\n2\n3\nx4\nobjno 0 0\n") == (
        "bad.sol: line 15: expected one of the primal values (a number), found 'x4'")


def test_missing_options_line():
    assert _error("Ipopt: something went wrong\n").startswith("bad.sol: line 2: no 'Options' line: the file is truncated")


def test_counts_that_cannot_be():
    assert "1 duals returned for 2 constraints" in _error("m\n\nOptions\n3\n1\n1\n0\n2\n1\n2\n2\n")


def test_garbage_instead_of_objno():
    assert "expected 'objno" in _error(GOOD_HEAD + "1\n2\n3\n4\nbogus 1\n")


def test_suffix_index_outside_the_variables():
    assert "index 5, but there are only 2 vars" in _error(GOOD_HEAD + "1\n2\n3\n4\nobjno 0 0\nsuffix 4 1 3 0 0\nzL\n5 1.0\n")


def test_suffix_value_line_damaged():
    assert "line 19: suffix 'zL': expected 'index value', found '0 x'" in _error(GOOD_HEAD + "1\n2\n3\n4\nobjno 0 0\nsuffix 4 1 3 0 0\nzL\n0 x\n")


def test_empty_file():
    assert "empty" in _error(b"")


def test_truncated_binary_names_the_byte_offset():
    data = _hand_binary("<")
    message = _error(data[:150])
    assert message.startswith("bad.sol: byte ") and "truncated" in message


def test_binary_record_with_wrong_end_mark():
    data = bytearray(_hand_binary("<"))
    data[14 + 4 + 29] = 99  # the end mark of the message record
    assert "ends with length" in _error(bytes(data))


def test_read_sol_on_a_missing_file(tmp_path):
    with pytest.raises(SolFormatError, match="no.sol: open"):
        read_sol(tmp_path / "no.sol")


def test_pyomos_reader_agrees_with_what_we_write(tmp_path):
    asl = pytest.importorskip("pyomo.contrib.solver.solvers.asl_sol_reader")
    path = write_sol(tmp_path / "peer.sol", _sample())
    with open(path) as f:
        peer = asl.parse_asl_sol_file(f)
    assert peer.message == "solver: done\nsecond line"
    assert peer.primals == [np.inf, 1 / 3] and peer.duals == [0.1, -1e300, 5e-324]
    assert (peer.objno, peer.solve_code) == (0, 401)
    assert peer.var_suffixes == {"zL": {1: 0.125}} and peer.con_suffixes == {"sstatus": {0: 1, 2: 3}}
    assert peer.problem_suffixes == {"iters": 7}
