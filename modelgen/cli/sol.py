"""``modelgen sol FILE.sol``: print a ``.sol`` file readably, with names from ``.row``/``.col`` when present."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modelgen.errors import ModelgenError
from modelgen.nl.names import read_names
from modelgen.nl.reader import read_nl
from modelgen.sol import SolFile, Suffix, read_sol
from modelgen.solvers import check_sol_matches, objective_at, status_from_code
from modelgen.templating import render_template


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sol`` sub-command."""
    parser = subparsers.add_parser("sol", help="print a .sol file readably",
                                   description="Print a .sol file (text or binary): message, status, options, "
                                               "primal and dual values and suffixes, named from FILE.row/FILE.col "
                                               "(beside the .sol, or beside the .nl given with --nl).")
    parser.add_argument("sol", metavar="FILE.sol", type=Path, help="the solver's result file")
    parser.add_argument("--nl", metavar="FILE.nl", type=Path,
                        help="the problem it answers: checks the counts and evaluates the objective at the returned point")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Print the listing; returns the exit status (2 when a file cannot be read or they do not match)."""
    try:
        print(listing(args.sol, args.nl), end="")
    except ModelgenError as exc:
        print(f"modelgen: {exc}", file=sys.stderr)
        return 2
    return 0


@dataclass
class Table:
    """A titled two-column table of names and formatted values."""

    title: str
    rows: list[tuple[str, str]]

    @property
    def width(self) -> int:
        return max((len(name) for name, _ in self.rows), default=0)


def listing(sol_path: Path, nl_path: Path | None = None) -> str:
    """The text that ``modelgen sol`` prints for ``sol_path`` (checked against ``nl_path`` when given)."""
    sol = read_sol(sol_path)
    stub = _stub(nl_path or sol_path)
    notes: list[str] = []
    cols = _names(stub.with_name(stub.name + ".col"), sol.n_vars, "_svar", notes)
    rows = _names(stub.with_name(stub.name + ".row"), sol.n_cons, "_scon", notes, extra=True)
    objective = _objective(nl_path, sol, sol_path) if nl_path is not None else None
    code = sol.solve_result_num
    status = "not stated (no objno line)" if code is None else f"{status_from_code(code).word} (solve_result_num {code})"
    if sol.objno is not None:
        status += f", objective number {sol.objno}"
    tables = [t for t in (_values_table("variable values", cols, sol.primals),
                          _values_table("constraint duals", rows, sol.duals)) if t.rows]
    tables += [_suffix_table(s, cols, rows, sol.n_cons) for s in sol.suffixes.values()]
    if sol.trailer:
        notes.append(f"{len(sol.trailer.splitlines())} lines after the suffixes were not read")
    return render_template(
        "sol_listing.txt.j2", path=str(sol_path), layout="binary" if sol.binary else "text",
        message=sol.message.replace("\n", "\n" + " " * 13) or "-", status=status,
        options=" ".join(map(str, sol.options)) + (f" (vbtol {sol.vbtol:g})" if sol.vbtol is not None else ""),
        n_vars=sol.n_vars, n_primals=sol.n_primals, n_cons=sol.n_cons, n_duals=sol.n_duals,
        objective=None if objective is None else f"{objective:.12g} (evaluated at the returned point)",
        notes=notes, tables=tables)


def _stub(path: Path) -> Path:
    return path.with_suffix("") if path.suffix in (".sol", ".nl") else path


def _names(path: Path, n: int, default: str, notes: list[str], extra: bool = False) -> list[str]:
    """Names from a ``.row``/``.col`` file (a ``.row`` also lists objectives, so it may be longer), else AMPL's ``_svar[i]``."""
    names = read_names(path)
    fallback = [f"{default}[{i + 1}]" for i in range(n)]
    if names is None:
        return fallback
    if len(names) < n or (not extra and len(names) != n):
        notes.append(f"names in {path} ignored: {len(names)} lines for {n} entries")
        return fallback
    return names


def _format(value: float | int) -> str:
    return f"{value:.10g}"


def _values_table(title: str, names: list[str], values: np.ndarray) -> Table:
    return Table(title, [(names[i], _format(v)) for i, v in enumerate(values.tolist())])


def _suffix_table(suffix: Suffix, cols: list[str], rows: list[str], n_cons: int) -> Table:
    kind = "real" if suffix.real else "integer"
    title = f"suffix {suffix.name} on {suffix.target} ({kind}, {suffix.index.size} nonzero)"
    names = [_entity_name(suffix.target, i, cols, rows, n_cons) for i in suffix.index.tolist()]
    return Table(title, [(name, _format(v)) for name, v in zip(names, suffix.values.tolist())])


def _entity_name(target: str, i: int, cols: list[str], rows: list[str], n_cons: int) -> str:
    """The name of entry ``i`` of a suffix on ``target``; a ``.row`` lists the objectives after the constraints."""
    if target == "var":
        return cols[i]
    if target == "con":
        return rows[i]
    if target == "obj":
        return rows[n_cons + i] if n_cons + i < len(rows) else f"_sobj[{i + 1}]"
    return "problem"


def _objective(nl_path: Path, sol: SolFile, sol_path: Path) -> float | None:
    """Check the ``.sol`` against the ``.nl`` and evaluate the used objective at the returned point."""
    problem = read_nl(nl_path)
    check_sol_matches(sol, problem.n_vars, problem.n_cons, sol_path)
    return objective_at(problem, sol)
