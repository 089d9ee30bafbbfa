"""``modelgen sol``: a .sol printed readably, named from .row/.col, checked against its .nl."""

import argparse

import numpy as np
import pytest

import modelgen as mg
from modelgen.cli import sol as sol_cli
from modelgen.sol import SolFile, Suffix, write_sol


def run_sol(argv, capsys):
    parser = argparse.ArgumentParser(prog="modelgen")
    sol_cli.register(parser.add_subparsers(required=True))
    args = parser.parse_args(["sol", *argv])
    code = args.func(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def sample(n_vars=3, n_cons=2) -> SolFile:
    suffixes = {("var", "zL"): Suffix("zL", 4, np.array([2]), np.array([0.5])),
                ("con", "sstatus"): Suffix("sstatus", 1, np.array([1]), np.array([3])),
                ("obj", "relgap"): Suffix("relgap", 6, np.array([0]), np.array([1e-6]))}
    return SolFile("solver: done\nsecond line", [1, 1, 0], n_cons, n_cons, n_vars, n_vars,
                   np.arange(n_cons) + 0.5, np.arange(n_vars) * 1.25, 0, 0, suffixes)


def test_listing_with_names_from_row_and_col(tmp_path, capsys):
    write_sol(tmp_path / "p.sol", sample())
    (tmp_path / "p.col").write_text("x[0]\nx[1]\nspeed\n")
    (tmp_path / "p.row").write_text("dyn[0]\nlimit\ncost\n")
    code, out, _ = run_sol([str(tmp_path / "p.sol")], capsys)
    assert code == 0
    assert out.splitlines()[:6] == [
        f"{tmp_path / 'p.sol'}: text .sol",
        "message      solver: done",
        "             second line",
        "status       solved (solve_result_num 0), objective number 0",
        "options      1 1 0",
        "variables    3, 3 values returned",
    ]
    assert "  speed  2.5" in out and "  limit   1.5" in out
    assert "suffix zL on var (real, 1 nonzero)\n  speed  0.5" in out
    assert "suffix sstatus on con (integer, 1 nonzero)\n  limit  3" in out
    assert "suffix relgap on obj (real, 1 nonzero)\n  cost  1e-06" in out


def test_listing_without_names_uses_ampls_defaults_and_reads_binary(tmp_path, capsys):
    write_sol(tmp_path / "q.sol", sample(), binary=True)
    (tmp_path / "q.col").write_text("only-one\n")
    code, out, _ = run_sol([str(tmp_path / "q.sol")], capsys)
    assert code == 0 and ": binary .sol" in out
    assert "  _svar[3]  2.5" in out and "  _scon[2]  1.5" in out and "_sobj[1]" in out
    assert "names in " in out and "ignored: 1 lines for 3 entries" in out


def test_listing_checks_against_the_nl_and_evaluates_the_objective(tmp_path, capsys):
    m = mg.Model("chk")
    x = m.var("x", shape=3)
    m.minimize(mg.sum(x ** 2))
    m.subject_to("c", x[0] + x[1] >= 1)
    m.subject_to("d", x[2] <= 4)
    nlmap = mg.write_nl(m, tmp_path / "chk")
    write_sol(tmp_path / "other.sol", sample())
    code, out, _ = run_sol([str(tmp_path / "other.sol"), "--nl", str(nlmap.nl_path)], capsys)
    assert code == 0
    assert "objective    7.8125 (evaluated at the returned point)" in out
    assert "  x[2]  2.5" in out
    write_sol(tmp_path / "wrong.sol", sample(n_vars=4))
    code, _, err = run_sol([str(tmp_path / "wrong.sol"), "--nl", str(nlmap.nl_path)], capsys)
    assert code == 2 and err.startswith(f"modelgen: {tmp_path / 'wrong.sol'}: counts:") and "another problem" in err


@pytest.mark.parametrize("content", [b"", b"msg\n\nOptions\n3\n1\n"])
def test_unreadable_sol_is_a_clear_error(tmp_path, capsys, content):
    (tmp_path / "bad.sol").write_bytes(content)
    code, out, err = run_sol([str(tmp_path / "bad.sol")], capsys)
    assert code == 2 and out == "" and err.startswith(f"modelgen: {tmp_path / 'bad.sol'}: line ")
