"""``solve_scenario``: one trajectory scenario through load → initial → rounds → checks → figures.

This is the one entry point that ``modelgen solve``, ``modelgen table1``, the sweeps and the
benchmarks call. ``SolveOptions`` says how to solve, the
:class:`~modelgen.trajectory.scenario.Scenario` what to solve; the answer is a
:class:`~modelgen.trajectory.outcome.ScenarioResult`, whose ``to_json`` is the content of
``results.json``. The rounds (build → write → solve → read, then a verdict on the next NLP) are
values made in :mod:`round_loop`; figures are drawn by the writer the caller passes
(``SolveOptions.figures``, e.g. :class:`modelgen.report.figures.ScenarioFigures`).

The time limit covers the whole case, all rounds included (:mod:`stage_clock`). A case stopped by
its limit still gets its ``results.json``: status ``limit``, with the last point read back and
checked, or a plain statement that there is no point.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

from modelgen import solvers
from modelgen.errors import ModelgenError
from modelgen.result import Result
from modelgen.runner import STOP_GRACE_S, SolverProfile
from modelgen.trajectory import checks, initial, prioritized, rounds
from modelgen.trajectory.nodes import make_grid
from modelgen.trajectory.outcome import ScenarioResult, write_json
from modelgen.trajectory.prioritized import VehiclePlan
from modelgen.trajectory.round_loop import (Answer, RoundLog, RoundPlan, SolverSetup, WriteSettings, refinement_passes,
                                           run_rounds, settle)
from modelgen.trajectory.scenario import Scenario, load
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.stage_clock import StageCallback, StageClock, TimeLimitReached
from modelgen.trajectory.stage_lines import certify_line, checks_line, initial_line, load_line

STAGES = ("load", "initial", "build", "write", "solve", "read", "certify", "refine", "checks", "plots")
ROUND_STAGES = ("build", "write", "solve", "read", "certify", "refine")
LIMIT_MARGIN_S = 2.0
PLANNERS = ("coupled", "prioritized")
FigureWriter = Callable[[Scenario, list[Trajectory], "dict[str, Any] | None", Path], dict[str, str]]

__all__ = ["LIMIT_MARGIN_S", "ROUND_STAGES", "STAGES", "FigureWriter", "Plan", "ScenarioResult", "SolveOptions",
           "TimeLimitReached", "check_all", "initial_guesses", "solve_scenario"]


@dataclass(frozen=True)
class SolveOptions:
    """How to solve a scenario.

    ``solver``: a name or path (None: the scenario's ``[solver] name``, else the default of
    :func:`modelgen.solvers.find_solver`); ``solver_options`` win over the scenario's, which win
    over the trajectory defaults of the solver's profile (:mod:`solver_settings`); ``profile``: a
    :class:`~modelgen.runner.SolverProfile` or its name (None: chosen from the solver file);
    ``time_limit``: wall seconds for the whole case; ``stop_grace``: seconds a stopped solver gets
    to write its ``.sol``; ``out_dir``: where the files go (None: a temporary folder, removed
    afterwards); ``figures``: draws the figures of the answer into the output folder,
    ``figures(scenario, trajectories, separation_check, folder) -> {name: path}`` (None: no
    figures); ``binary``: a binary ``.nl``; ``comments``: ``#`` comments in a text ``.nl``; ``log``:
    a stream that gets the solver's log live; ``avoidance``, ``refine``: override the scenario's;
    ``paper``: the paper's setting (see :meth:`Plan.of`); ``planner``: ``coupled`` (one NLP for all
    vehicles) or ``prioritized`` (each vehicle in turn avoids those before it, :mod:`prioritized`).
    """

    solver: str | os.PathLike | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    profile: SolverProfile | str | None = None
    time_limit: float | None = None
    stop_grace: float = STOP_GRACE_S
    out_dir: str | os.PathLike | None = None
    figures: FigureWriter | None = None
    binary: bool = False
    comments: bool = True
    log: TextIO | None = None
    avoidance: str | None = None
    refine: bool | None = None
    paper: bool = False
    planner: str = "coupled"


@dataclass(frozen=True)
class Plan:
    """What the solve of one scenario does, from its own settings and the options that override them."""

    scenario: Scenario
    rounds: RoundPlan

    @classmethod
    def of(cls, options: SolveOptions, sc: Scenario) -> Plan:
        """``paper``: all interval pairs, uniform evaluation points, no refinement, substituted states."""
        if options.paper:
            sc = replace(sc, discretisation=replace(sc.discretisation, eval_states="substitute"))
        mode = "all" if options.paper else (options.avoidance or sc.avoidance.mode)
        refine_on = not options.paper and (sc.refinement.enabled if options.refine is None else options.refine)
        several = sc.separation is not None and len(sc.vehicles) > 1
        return cls(sc, RoundPlan(mode == "rounds" and several, sc.avoidance.initial_margin, sc.avoidance.margin,
                                 sc.avoidance.max_rounds, refine_on, sc.refinement.max_passes, sc.refinement.threshold))

    @property
    def mode(self) -> str:
        return "rounds" if self.rounds.in_rounds else "all"


def initial_guesses(sc: Scenario) -> list[Trajectory]:
    """The scenario's initial guess for every vehicle (straight lines or potential fields)."""
    d = sc.discretisation
    grid = make_grid(d.elements, d.nodes, d.eval_points, d.family)
    if sc.initial == "potential":
        return initial.potential_field(sc, grid)
    return [initial.straight_line(v, grid) for v in sc.vehicles]


def check_all(sc: Scenario, trajs: list[Trajectory]) -> dict[str, Any]:
    """The solver-independent checks: separation (several vehicles), obstacle incursion, re-integration."""
    return {
        "separation": checks.separation(trajs, sc.separation) if sc.separation and len(trajs) > 1 else None,
        "incursion": checks.obstacle_incursion(trajs, sc.obstacles),
        "reintegration": checks.reintegration_error(trajs),
    }


@dataclass
class _SoFar:
    """What a case has come to at any moment: all a time limit leaves, whichever stage it strikes in."""

    plan: Plan | None = None
    solver: SolverSetup | None = None
    initial_durations: dict[str, float] = field(default_factory=dict)
    log: RoundLog = field(default_factory=RoundLog)
    answer: Answer | None = None
    certification: rounds.Certification | None = None
    checks: dict[str, Any] | None = None
    files: dict[str, str] = field(default_factory=dict)
    limit: dict[str, Any] | None = None
    turns: list[VehiclePlan] = field(default_factory=list)
    planned: list[Trajectory] | None = None
    initial_note: str | None = None


def solve_scenario(scenario: Scenario | str | os.PathLike, options: SolveOptions = SolveOptions(),
                   on_stage: StageCallback | None = None) -> ScenarioResult:
    """Load, solve in rounds, check and draw one scenario (a Scenario, a bundled name or a file).

    ``on_stage(stage, message, seconds)`` is called once per stage that runs (see ``STAGES``); the
    stages of ``ROUND_STAGES`` run once per round, ``initial`` again when a first round that ended
    locally infeasible from straight lines is planned again from potential fields, and ``limit``
    or ``refine`` report what stopped.
    With ``options.out_dir`` the files, ``results.json`` included, stay there; its ``.nl``, ``.sol``
    and log are those of the answer reported (a refined NLP that failed keeps its own as
    ``roundN-refined.*``).
    """
    clock = StageClock(options.time_limit, on_stage or (lambda *_: None), LIMIT_MARGIN_S)
    out, temporary = _out_dir(options.out_dir)
    so_far = _SoFar()
    try:
        with clock.limit_alarm():
            _solve(scenario, options, clock, out, so_far)
    except TimeLimitReached as exc:
        so_far.limit = {"kind": "time", "seconds": options.time_limit, "stage": clock.stage, "message": str(exc)}
        clock.report("limit", str(exc), clock.elapsed())
    outcome = _prioritized_outcome(so_far, clock) if options.planner == "prioritized" else _outcome(so_far, clock)
    if temporary:
        shutil.rmtree(out, ignore_errors=True)
        outcome.files = {}
    else:
        outcome.files["results"] = str(out / "results.json")
        write_json(out / "results.json", outcome.to_json())
    return outcome


def _solve(scenario: Scenario | str | os.PathLike, options: SolveOptions, clock: StageClock, out: Path,
           so_far: _SoFar) -> None:
    """The stages in order; each hands its value to the next, and ``so_far`` keeps them."""
    loaded = clock.timed("load", lambda: scenario if isinstance(scenario, Scenario) else load(os.fspath(scenario)),
                         load_line)
    if options.planner not in PLANNERS:
        raise ModelgenError(f"unknown planner {options.planner!r} (known: {', '.join(PLANNERS)})")
    plan = so_far.plan = Plan.of(options, loaded)
    sc = plan.scenario
    guesses = clock.timed("initial", lambda: initial_guesses(sc), lambda g: initial_line(sc, g))
    so_far.initial_durations = {g.name: g.T for g in guesses}
    path = solvers.find_solver(options.solver or sc.solver)
    solver = so_far.solver = SolverSetup(path, solvers.solver_profile(options.profile, path),
                                         {**sc.solver_options, **options.solver_options}, plan.rounds.in_rounds)
    files = WriteSettings(out, sc.name, options.binary, options.comments, options.log, options.stop_grace)
    if options.planner == "prioritized":
        so_far.files = {"prioritized": str(out / "prioritized")}
        trajs = so_far.planned = prioritized.plan_in_turn(clock, sc, plan.rounds, guesses, solver, files, so_far.turns)
    else:
        so_far.files = {suffix[1:]: str(out / f"{sc.name}{suffix}") for suffix in (".nl", ".row", ".col", ".sol", ".log")}
        run_rounds(clock, sc, plan.rounds, guesses, solver, files, so_far.log)
        if _stuck_at_the_start(sc, so_far.log):
            first = so_far.log.rounds[0].result
            so_far.initial_note = (f"from the straight-line guess round 1 ended {first.status.word} after "
                                   f"{sum(a.result.iterations or 0 for a in so_far.log.attempts)} iterations; "
                                   "planned again from potential fields")
            clock.report("initial", so_far.initial_note, 0.0)
            sc = replace(sc, initial="potential")
            plan = so_far.plan = replace(plan, scenario=sc)
            guesses = clock.timed("initial", lambda: initial_guesses(sc), lambda g: initial_line(sc, g))
            so_far.initial_durations = {g.name: g.T for g in guesses}
            so_far.log = RoundLog(attempts=list(so_far.log.attempts))
            run_rounds(clock, sc, plan.rounds, guesses, solver, files, so_far.log)
        answer = so_far.answer = settle(clock, so_far.log, files)
        so_far.files.update(answer.rejected_files)
        so_far.certification = _certification(clock, plan, answer)
        trajs = answer.round.trajectories
    if not trajs:
        clock.report("checks", "skipped (no point to check)", 0.0)
        return
    found = so_far.checks = clock.timed("checks", lambda: check_all(sc, trajs), checks_line)
    if options.figures is None:
        return
    if clock.past_deadline():
        clock.report("plots", "skipped: the time limit has passed", 0.0)
        return
    figures = clock.timed("plots", lambda: options.figures(sc, trajs, found["separation"], out),
                          lambda f: ", ".join(Path(p).name for p in f.values()))
    so_far.files.update(figures)


def _stuck_at_the_start(sc: Scenario, log: RoundLog) -> bool:
    """Straight lines through each other can leave Ipopt at a point of local infeasibility (or a
    failed restoration) that no option of the retry avoids, where potential fields, which start
    the vehicles apart, lead to a solution: a first round that ended so from the straight-line
    guess is planned again from them."""
    only = log.rounds[0] if len(log.rounds) == 1 else None
    return (sc.initial == "straight" and only is not None and only.limit is None
            and only.result.status.word in ("infeasible", "failure"))


def _certification(clock: StageClock, plan: Plan, answer: Answer) -> rounds.Certification | None:
    """The certification of the interval pairs left out of the answer's NLP (rounds only); the
    verdict's when the answer was judged, else made at its point (a ``certify`` stage)."""
    reported = answer.round
    if reported.verdict is not None and reported.verdict.certification is not None:
        return reported.verdict.certification
    if plan.rounds.in_rounds and reported.problem.zone is not None and reported.trajectories:
        return clock.timed("certify", lambda: rounds.certification(reported.problem, reported.trajectories),
                           certify_line)
    return None


def _outcome(so_far: _SoFar, clock: StageClock) -> ScenarioResult:
    """The ScenarioResult of what the case came to."""
    log, plan = so_far.log, so_far.plan
    reported = so_far.answer.round if so_far.answer else (log.read or log.rounds or [None])[-1]
    res = reported.result if reported else None
    trajs = (reported.trajectories or []) if reported else []
    limit = (reported.limit if reported else None) or so_far.limit
    status = _doubtful("limit" if limit else (res.status.word if res else "error"), so_far, so_far.certification)
    if limit is not None and not trajs:
        limit = {**limit, "message": limit["message"] + ("; the solver returned no point" if res is not None
                                                          else "; no point was computed")}
    prob = reported.problem if reported else None
    return ScenarioResult(
        status=status, solve_result_num=res.solve_result_num if res else None,
        message=res.message if res else (limit or {}).get("message", ""),
        objective_scaled=res.objective if res else None, trajectories=trajs,
        n_vars=prob.model.n_vars if prob else 0, n_cons=prob.model.n_cons if prob else 0,
        n_pair_intervals=prob.n_pair_intervals if prob else 0, limit=limit, result=res,
        avoidance=plan.mode if plan else "all", rounds=[r.record() for r in log.rounds],
        refinement_passes=refinement_passes(log),
        refinement_note=so_far.answer.refinement_note if so_far.answer else None,
        **_shared_fields(so_far, clock, [a.result for a in log.attempts], res is not None, so_far.certification))


def _prioritized_outcome(so_far: _SoFar, clock: StageClock) -> ScenarioResult:
    """The ScenarioResult of planning the vehicles in turn: every turn's rounds, the plans together."""
    plan, turns = so_far.plan, so_far.turns
    last = turns[-1].answer.round if turns else None
    res = last.result if last else None
    trajs = so_far.planned or []
    limit = (last.limit if last else None) or so_far.limit
    cert = prioritized.certification(turns)
    status = _doubtful("limit" if limit else ("error" if res is None else ("solved" if trajs else res.status.word)),
                       so_far, cert)
    if limit is not None and not trajs:
        limit = {**limit, "message": limit["message"] + "; not every vehicle was planned"}
    message = res.message if res else (limit or {}).get("message", "")
    if turns and not trajs and res is not None:
        message = f"vehicle {turns[-1].vehicle}: {message}"
    problems = [t.answer.round.problem for t in turns]
    return ScenarioResult(
        status=status, solve_result_num=res.solve_result_num if res else None, message=message,
        objective_scaled=prioritized.objective_scaled(plan.scenario, trajs) if trajs else None, trajectories=trajs,
        n_vars=sum(p.model.n_vars for p in problems), n_cons=sum(p.model.n_cons for p in problems),
        n_pair_intervals=sum(p.n_pair_intervals for p in problems), limit=limit, result=None,
        avoidance="rounds", planner="prioritized", rounds=prioritized.records(turns),
        **_shared_fields(so_far, clock, [a.result for t in turns for a in t.log.attempts], res is not None, cert))


def _shared_fields(so_far: _SoFar, clock: StageClock, results: list[Result], solved: bool,
                   cert: rounds.Certification | None) -> dict[str, Any]:
    """The fields of a ScenarioResult that either planner fills alike: totals over every solver
    run (``results``; None when no run returned a result), times, checks, files, the solver and
    the certification ``cert`` of the pairs left out."""
    kkt = [r.kkt_s for r in results if r.kkt_s is not None]
    solver = so_far.solver
    return {
        "scenario": so_far.plan.scenario if so_far.plan else None,
        "iterations": sum(r.iterations or 0 for r in results) if solved else None,
        "solver_time_s": sum(r.solver_time_s or 0.0 for r in results) if solved else None,
        "kkt_time_s": (sum(kkt) if kkt else None) if solved else None,
        "times": clock.times, "wall_time_s": clock.elapsed(), "checks": so_far.checks, "files": dict(so_far.files),
        "solver": str(solver.path) if solver else None, "solver_options": solver.options(warm=False) if solver else {},
        "pairs_certified": None if cert is None else cert.proved + cert.certified,
        "pairs_uncertified": None if cert is None else cert.n_uncertified,
        "initial_durations": so_far.initial_durations,
        "initial_note": so_far.initial_note,
    }


def _doubtful(status: str, so_far: _SoFar, cert: rounds.Certification | None) -> str:
    """``solved`` becomes ``solved_doubtful`` when a left-out interval pair has no certificate, or
    when refinement ran out of passes with the polynomials still closer than its threshold."""
    if status != "solved":
        return status
    if cert is not None and cert.n_uncertified:
        return "solved_doubtful"
    separation = (so_far.checks or {}).get("separation")
    threshold = so_far.plan.rounds.threshold
    if so_far.plan.rounds.refine and separation and separation["min_ratio_poly"] < threshold:
        return "solved_doubtful"
    return status


def _out_dir(path: str | os.PathLike | None) -> tuple[Path, bool]:
    """The output folder (created) and whether it is a temporary one."""
    if path is None:
        return Path(tempfile.mkdtemp(prefix="modelgen-scenario-")), True
    out = Path(path).expanduser().resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelgenError(f"cannot create the output folder {out}: {exc.strerror or exc}") from exc
    return out, False
