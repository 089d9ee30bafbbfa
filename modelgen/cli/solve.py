"""``modelgen solve SCENARIO``: build, write, solve, read, check and plot one trajectory scenario.

Writes into ``--out DIR``: the commented ``.nl`` with ``.row``/``.col``, the ``.sol``, the solver
log, the PNG figures and ``results.json``; prints one progress line per stage.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

import modelgen as mg
from modelgen import solvers
from modelgen.errors import ModelgenError
from modelgen.trajectory import checks, initial, problem, scenario
from modelgen.trajectory.nodes import NODE_FAMILIES


def register(subparsers: Any) -> None:
    """Add the ``solve`` sub-command."""
    p = subparsers.add_parser("solve", help="solve a trajectory scenario (bundled name or file)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help=f"a bundled scenario ({', '.join(scenario.bundled_names())}) or a .toml/.json file")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: results/<scenario>)")
    p.add_argument("--elements", type=int, help="elements per trajectory")
    p.add_argument("--nodes", type=int, help="collocation nodes per element")
    p.add_argument("--eval-points", type=int, help="uniform evaluation points per trajectory")
    p.add_argument("--family", choices=NODE_FAMILIES, help="node family (Chebyshev or Legendre Gauss-Lobatto)")
    p.add_argument("--init", choices=scenario.INITIAL_METHODS, help="initial guess (default: the scenario's)")
    p.add_argument("--prune", action=argparse.BooleanOptionalAction, default=None,
                   help="drop interval pairs that can never overlap in time")
    p.add_argument("--dual-time-bound", type=float, help="bound |y_t| on pair duals (0: none)")
    p.add_argument("--solver", help="AMPL solver name or path (default: the scenario's, else solver_bin/bin/ipopt)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="solver option (repeatable)")
    p.add_argument("--timeout", type=float, help="wall-clock limit of the solve, seconds")
    p.add_argument("--binary", action="store_true", help="write a binary .nl (no comments then)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--log", action="store_true", help="stream the solver's log")
    p.add_argument("--json", action="store_true", help="print results.json to stdout at the end")
    p.set_defaults(func=run_command)


def _stage(n: int, total: int, name: str, text: str, seconds: float | None = None) -> None:
    took = f" ({seconds:.3f} s)" if seconds is not None else ""
    print(f"[{n}/{total}] {name:<8} {text}{took}", flush=True)


def configure(args: argparse.Namespace) -> scenario.Scenario:
    """The scenario with the command line's overrides applied."""
    sc = scenario.load(args.scenario)
    sc = problem.with_discretisation(sc, args.elements, args.nodes, args.eval_points, args.family)
    if args.init:
        sc = replace(sc, initial=args.init)
    if sc.separation and (args.prune is not None or args.dual_time_bound is not None):
        sep = sc.separation
        sc = replace(sc, separation=replace(
            sep, prune=sep.prune if args.prune is None else args.prune,
            dual_time_bound=sep.dual_time_bound if args.dual_time_bound is None else args.dual_time_bound))
    return sc


def run_command(args: argparse.Namespace) -> int:
    """Run the pipeline; exit 0 when the solver reports a solution, 1 otherwise."""
    results = run_pipeline(args)
    if args.json:
        print(json.dumps(results, indent=2))
    return 0 if results["status"] in ("solved", "solved_doubtful") else 1


def run_pipeline(args: argparse.Namespace) -> dict[str, Any]:
    """Every stage of ``modelgen solve``; returns the content of ``results.json``."""
    total = 7 if args.no_plots else 8
    start = time.perf_counter()
    sc = configure(args)
    out = _out_dir(args.out or Path("results") / sc.name)
    d = sc.discretisation
    _stage(1, total, "load", f"{sc.name}: {len(sc.vehicles)} vehicle(s), {len(sc.obstacles)} obstacle(s); "
           f"{d.elements} element(s) x {d.nodes} {d.family.upper()} nodes, {d.eval_points} evaluation points",
           time.perf_counter() - start)

    t = time.perf_counter()
    prob = problem.build(sc)
    times = {"build": time.perf_counter() - t}
    m = prob.model
    _stage(2, total, "build", f"{m.n_vars} variables, {m.n_cons} constraints, "
           f"{prob.n_pair_intervals} interval pairs", times["build"])

    t = time.perf_counter()
    guesses = (initial.potential_field(sc, prob.grid) if sc.initial == "potential"
               else [initial.straight_line(v, prob.grid) for v in sc.vehicles])
    problem.initialise(prob, guesses)
    times["initial"] = time.perf_counter() - t
    _stage(3, total, "initial", f"{sc.initial} guess, duals from it; durations "
           + ", ".join(f"{g.name}={g.T:.2f}s" for g in guesses), times["initial"])

    t = time.perf_counter()
    stub = out / sc.name
    nlmap = mg.write_nl(m, stub, binary=args.binary, comments=not args.binary, names=True)
    times["write"] = time.perf_counter() - t
    _stage(4, total, "write", f"{nlmap.nl_path}", times["write"])

    options = {**sc.solver_options, **solvers.parse_options(args.option)}
    result = solvers.solve_nl(nlmap.nl_path, args.solver or (None if sc.solver == "ipopt" else sc.solver),
                              options, args.timeout, sys.stdout if args.log else None)
    times["solve"] = result.times.get("solve")
    log_path = stub.with_name(stub.name + ".log")
    log_path.write_text(result.log)
    _stage(5, total, "solve", f"{result.status.word}: {result.message.splitlines()[0] if result.message else ''}; "
           f"{result.iterations} iterations, solver time {result.solver_time_s} s", times["solve"])

    t = time.perf_counter()
    x_flat = np.full(m.n_vars, np.nan)
    x_flat[nlmap.var_perm] = result.x_flat
    trajs = problem.trajectories(prob, lambda v: x_flat[v.start:v.start + v.size].reshape(v.shape))
    times["read"] = (result.times.get("read") or 0.0) + time.perf_counter() - t
    usable = bool(np.isfinite(x_flat).all())
    finishing = {tr.name: tr.tf for tr in trajs}
    _stage(6, total, "read", ("finishing times " + ", ".join(f"{k} = {v:.3f} s" for k, v in finishing.items()))
           if usable else "the solver returned no point", times["read"])

    t = time.perf_counter()
    found = run_checks(sc, trajs) if usable else None
    times["checks"] = time.perf_counter() - t
    _stage(7, total, "checks", _checks_line(found), times["checks"])

    figures: dict[str, str] = {}
    if not args.no_plots and usable:
        from modelgen.report import plots

        t = time.perf_counter()
        sep = found["separation"]
        figures = plots.write_figures(sc, trajs, out, sep["pairs"] if sep else None)
        times["plots"] = time.perf_counter() - t
        _stage(8, total, "plots", ", ".join(Path(p).name for p in figures.values()), times["plots"])

    files = {"nl": str(nlmap.nl_path), "row": str(nlmap.row_path), "col": str(nlmap.col_path),
             "sol": str(solvers.sol_path_for(Path(nlmap.nl_path))), "log": str(log_path), **figures,
             "results": str(out / "results.json")}
    results = _jsonable(_results(sc, prob, result, times, trajs if usable else [], found, options, files))
    Path(files["results"]).write_text(json.dumps(results, indent=2) + "\n")
    print(f"results: {files['results']} (total {time.perf_counter() - start:.2f} s)", flush=True)
    return results


def _out_dir(path: Path) -> Path:
    out = path.resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelgenError(f"cannot create the output folder {out}: {exc.strerror or exc}") from exc
    return out


def run_checks(sc: scenario.Scenario, trajs: list[Any]) -> dict[str, Any]:
    """The solver-independent checks: separation (several vehicles), obstacle incursion, re-integration."""
    return {
        "separation": checks.separation(trajs, sc.separation) if sc.separation and len(trajs) > 1 else None,
        "incursion": checks.obstacle_incursion(trajs, sc.obstacles),
        "reintegration": checks.reintegration_error(trajs),
    }


def _checks_line(found: dict[str, Any] | None) -> str:
    if found is None:
        return "skipped (no point to check)"
    sep, inc, rei = found["separation"], found["incursion"], found["reintegration"]
    text = f"separation ratio {sep['min_ratio']:.4f} (straight), {sep['min_ratio_poly']:.4f} (polynomial); " if sep else ""
    return (text + f"obstacle incursion {inc['max_incursion']:.2e} (straight), {inc['max_incursion_poly']:.2e} "
            f"(polynomial); re-integration error {rei['max_relative_error']:.2e}")


def _results(sc: scenario.Scenario, prob: problem.Problem, result: Any, times: dict[str, Any], trajs: list[Any],
             found: dict[str, Any] | None, options: dict[str, Any], files: dict[str, str]) -> dict[str, Any]:
    """The content of ``results.json`` (times in seconds, the objective in the scenario's time unit)."""
    found = found or {"separation": None, "incursion": None, "reintegration": None}
    sep, inc, rei = found["separation"], found["incursion"], found["reintegration"]
    d = sc.discretisation
    return {
        "scenario": sc.name,
        "source": sc.source,
        "status": result.status.word,
        "solve_result_num": result.solve_result_num,
        "message": result.message,
        "objective": None if result.objective is None else result.objective * sc.time,
        "objective_scaled": result.objective,
        "iterations": result.iterations,
        "solver_time_s": result.solver_time_s,
        "pipeline_time_s": sum(times[k] or 0.0 for k in ("build", "write", "solve", "read")),
        "times": times,
        "finishing_times": {tr.name: tr.tf for tr in trajs},
        "durations": {tr.name: tr.T for tr in trajs},
        "min_separation_ratio": None if sep is None else sep["min_ratio"],
        "min_separation_ratio_poly": None if sep is None else sep["min_ratio_poly"],
        "separation": sep,
        "max_obstacle_incursion": None if inc is None else inc["max_incursion"],
        "max_obstacle_incursion_poly": None if inc is None else inc["max_incursion_poly"],
        "obstacles": None if inc is None else inc["obstacles"],
        "reintegration_error": None if rei is None else rei["max_relative_error"],
        "reintegration": None if rei is None else rei["vehicles"],
        "trajectories": {tr.name: _trajectory_json(tr) for tr in trajs},
        "n_vars": prob.model.n_vars,
        "n_cons": prob.model.n_cons,
        "n_pair_intervals": prob.n_pair_intervals,
        "discretisation": {"elements": d.elements, "nodes": d.nodes, "eval_points": d.eval_points, "family": d.family},
        "initial": sc.initial,
        "solver": str(result.solver),
        "solver_options": options,
        "files": files,
    }


def _trajectory_json(tr: Any) -> dict[str, Any]:
    """States at the evaluation points and nodes, in user units, for plotting or checking elsewhere."""
    names = tr.model.state_names
    return {
        "t0": tr.t0, "tf": tr.tf,
        "eval_times": tr.eval_times.tolist(),
        "eval_states": dict(zip(names, tr.eval_states().tolist())),
        "node_times": tr.node_times.tolist(),
        "node_states": dict(zip(names, tr.X.tolist())),
    }


def _jsonable(value: Any) -> Any:
    """Non-finite floats become None (JSON has no inf/nan)."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
