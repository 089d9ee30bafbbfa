"""``solve_scenario``: one trajectory scenario through build → initial → write → solve → read → checks → plots.

This is the one entry point that ``modelgen solve``, ``modelgen table1`` and the benchmarks call.
``SolveOptions`` says how to solve, the :class:`~modelgen.trajectory.scenario.Scenario` what to
solve; the answer is a :class:`ScenarioResult`, whose :meth:`~ScenarioResult.to_json` is the
content of ``results.json``.

The time limit covers the whole case, all rounds included. The solver gets what is left of it as
its own wall-clock limit (it then returns its last point, status ``limit``); a stage in Python
that overruns it is interrupted (in the main thread) ``LIMIT_MARGIN_S`` later. A case stopped by its
limit still gets its ``results.json``: status ``limit``, with the last point mapped back and
checked, or a plain statement that there is no point.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from modelgen import solvers
from modelgen.errors import ModelgenError, SolverTimeoutError
from modelgen.result import ITERATION_LIMIT, Result, WarmStart
from modelgen.runner import STOP_GRACE_S, SolverProfile
from modelgen.trajectory import checks, initial, problem, refine, rounds
from modelgen.trajectory.nodes import make_grid
from modelgen.trajectory.scenario import Scenario, load
from modelgen.trajectory.solution import Trajectory

StageCallback = Callable[[str, str, float], None]
STAGES = ("load", "initial", "build", "write", "solve", "read", "checks", "plots")
ROUND_STAGES = ("build", "write", "solve", "read")
LIMIT_MARGIN_S = 2.0
LISTED_VEHICLES = 6  # progress lines name every vehicle's value up to this many vehicles


@dataclass(frozen=True)
class SolveOptions:
    """How to solve a scenario.

    ``solver``: a name or path (None: the scenario's ``[solver] name``, else the default of
    :func:`modelgen.solvers.find_solver`); ``solver_options`` win over the scenario's, which win
    over the profile's ``trajectory_options``; ``profile``: a
    :class:`~modelgen.runner.SolverProfile` or its name (None: chosen from the solver file);
    ``time_limit``: wall seconds for the whole case; ``stop_grace``: seconds a stopped solver gets
    to write its ``.sol``; ``out_dir``: where the files go (None: a temporary folder, removed
    afterwards); ``plots``: the PNG figures and the animated view ``animation.html``; ``gif``: the
    same animation as ``animation.gif`` (with plots); ``binary``: a binary ``.nl``; ``comments``: ``#``
    comments in a text ``.nl``; ``log``: a stream that gets the solver's log live.
    """

    solver: str | os.PathLike | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    profile: SolverProfile | str | None = None
    time_limit: float | None = None
    stop_grace: float = STOP_GRACE_S
    out_dir: str | os.PathLike | None = None
    plots: bool = True
    gif: bool = False
    binary: bool = False
    comments: bool = True
    log: TextIO | None = None
    avoidance: str | None = None
    refine: bool | None = None
    paper: bool = False


@dataclass(frozen=True)
class Plan:
    """What the solve of one scenario does, from its own settings and the options that override them."""

    scenario: Scenario
    rounds: bool
    initial_margin: float
    margin: float
    max_rounds: int
    refine: bool
    max_passes: int

    @classmethod
    def of(cls, options: SolveOptions, sc: Scenario) -> Plan:
        """``paper``: all interval pairs, uniform evaluation points, no refinement, substituted states."""
        if options.paper:
            sc = replace(sc, discretisation=replace(sc.discretisation, eval_states="substitute"))
        mode = "all" if options.paper else (options.avoidance or sc.avoidance.mode)
        refine_on = not options.paper and (sc.refinement.enabled if options.refine is None else options.refine)
        several = sc.separation is not None and len(sc.vehicles) > 1
        return cls(sc, mode == "rounds" and several, sc.avoidance.initial_margin, sc.avoidance.margin,
                   sc.avoidance.max_rounds, refine_on, sc.refinement.max_passes)

    @property
    def mode(self) -> str:
        return "rounds" if self.rounds else "all"


def initial_guesses(sc: Scenario) -> list[Trajectory]:
    """The scenario's initial guess for every vehicle (straight lines or potential fields)."""
    d = sc.discretisation
    grid = make_grid(d.elements, d.nodes, d.eval_points, d.family)
    if sc.initial == "potential":
        return initial.potential_field(sc, grid)
    return [initial.straight_line(v, grid) for v in sc.vehicles]


@dataclass
class ScenarioResult:
    """What a scenario came to: status, objective, times per stage, trajectories, checks and files."""

    scenario: Scenario
    status: str
    solve_result_num: int | None
    message: str
    objective_scaled: float | None
    iterations: int | None
    solver_time_s: float | None
    times: dict[str, float]
    trajectories: list[Trajectory]
    checks: dict[str, Any] | None
    files: dict[str, str]
    n_vars: int
    n_cons: int
    n_pair_intervals: int
    solver: str | None
    solver_options: dict[str, Any]
    wall_time_s: float
    limit: dict[str, Any] | None = None
    result: Result | None = None
    avoidance: str = "all"
    rounds: list[dict[str, Any]] = field(default_factory=list)
    refinement_passes: int = 0
    refinement_note: str | None = None
    pairs_certified: int | None = None
    pairs_uncertified: int | None = None
    kkt_time_s: float | None = None
    initial_durations: dict[str, float] = field(default_factory=dict)

    @property
    def objective(self) -> float | None:
        """The objective in the scenario's time unit (seconds)."""
        return None if self.objective_scaled is None else self.objective_scaled * self.scenario.time

    @property
    def pipeline_time_s(self) -> float:
        """Build + write + solve + read: the time from scenario to mapped solution."""
        return sum(self.times.get(k, 0.0) for k in ("build", "write", "solve", "read"))

    @property
    def finishing_times(self) -> dict[str, float]:
        return {tr.name: tr.tf for tr in self.trajectories}

    @property
    def has_point(self) -> bool:
        """True when the solver returned a point that was mapped back."""
        return bool(self.trajectories)

    def to_json(self) -> dict[str, Any]:
        """The content of ``results.json`` (times in seconds, the objective in the scenario's time unit)."""
        found = self.checks or {"separation": None, "incursion": None, "reintegration": None}
        sep, inc, rei = found["separation"], found["incursion"], found["reintegration"]
        sc, d = self.scenario, self.scenario.discretisation
        return _jsonable({
            "scenario": sc.name,
            "source": sc.source,
            "status": self.status,
            "solve_result_num": self.solve_result_num,
            "message": self.message,
            "objective": self.objective,
            "objective_scaled": self.objective_scaled,
            "iterations": self.iterations,
            "solver_time_s": self.solver_time_s,
            "kkt_time_s": self.kkt_time_s,
            "pipeline_time_s": self.pipeline_time_s,
            "wall_time_s": self.wall_time_s,
            "times": self.times,
            "limit": self.limit,
            "has_point": self.has_point,
            "finishing_times": self.finishing_times,
            "durations": {tr.name: tr.T for tr in self.trajectories},
            "initial_durations": self.initial_durations,
            "min_separation_ratio": None if sep is None else sep["min_ratio"],
            "min_separation_ratio_poly": None if sep is None else sep["min_ratio_poly"],
            "separation": sep,
            "max_obstacle_incursion": None if inc is None else inc["max_incursion"],
            "max_obstacle_incursion_poly": None if inc is None else inc["max_incursion_poly"],
            "obstacles": None if inc is None else inc["obstacles"],
            "reintegration_error": None if rei is None else rei["max_relative_error"],
            "reintegration": None if rei is None else rei["vehicles"],
            "trajectories": {tr.name: _trajectory_json(tr) for tr in self.trajectories},
            "n_vars": self.n_vars,
            "n_cons": self.n_cons,
            "n_pair_intervals": self.n_pair_intervals,
            "avoidance": self.avoidance,
            "rounds": self.rounds,
            "refinement_passes": self.refinement_passes,
            "refinement_note": self.refinement_note,
            "pairs_in_nlp": self.n_pair_intervals,
            "pairs_certified": self.pairs_certified,
            "pairs_uncertified": self.pairs_uncertified,
            "discretisation": {"elements": d.elements, "nodes": d.nodes, "eval_points": d.eval_points,
                               "family": d.family, "eval_states": d.eval_states},
            "initial": sc.initial,
            "solver": self.solver,
            "solver_options": self.solver_options,
            "files": self.files,
        })


class TimeLimitReached(ModelgenError):
    """The case's time limit passed during a stage run in Python."""


def solve_scenario(scenario: Scenario | str | os.PathLike, options: SolveOptions = SolveOptions(),
                   on_stage: StageCallback | None = None) -> ScenarioResult:
    """Build, write, solve, read back, check and plot one scenario (a Scenario, a bundled name or a file).

    ``on_stage(stage, message, seconds)`` is called once per stage that runs (see ``STAGES``); the
    stages of ``ROUND_STAGES`` run once per round, and ``limit`` or ``refine`` report what stopped.
    With ``options.out_dir`` the files, ``results.json`` included, stay there; its ``.nl``, ``.sol``
    and log are those of the answer reported (a refined NLP that failed keeps its own as
    ``roundN-refined.*``).
    """
    case = _Case(options, on_stage or (lambda *_: None))
    try:
        with case.limit_alarm():
            case.run(scenario)
    except TimeLimitReached as exc:
        case.limit_reached(str(exc))
    return case.finish()


class _Case:
    """The state of one scenario's solve while its stages run."""

    def __init__(self, options: SolveOptions, report: StageCallback):
        self.options, self.report = options, report
        self.start = time.perf_counter()
        self.deadline = None if options.time_limit is None else self.start + options.time_limit
        self.stage = "load"
        self.times: dict[str, float] = {}
        self.sc: Scenario | None = None
        self.prob: problem.Problem | None = None
        self.result: Result | None = None
        self.trajs: list[Trajectory] = []
        self.found: dict[str, Any] | None = None
        self.files: dict[str, str] = {}
        self.solver_path: Path | None = None
        self.solver_options: dict[str, Any] = {}
        self.warm_options: dict[str, Any] = {}
        self.limit: dict[str, Any] | None = None
        self.out, self.temporary = _out_dir(options.out_dir)
        self.plan: Plan | None = None
        self.profile: SolverProfile | None = None
        self.round = self.passes = self.iterations = 0
        self.solver_time = 0.0
        self.kkt_time: float | None = None   # summed over the solves whose logs report it
        self.history: list[dict[str, Any]] = []
        self.certification: rounds.Certification | None = None
        self.certified: tuple[problem.Problem, list[Trajectory]] | None = None   # what the certification is of
        self.refinement_note: str | None = None
        self.kept_round: int | None = None   # the round whose files are set aside while refined rounds run
        self.alarm = False
        self.initial_durations: dict[str, float] = {}

    def remaining(self) -> float | None:
        return None if self.deadline is None else self.deadline - time.perf_counter()

    def check_time(self, stage: str) -> None:
        """Stop before ``stage`` when the limit has passed."""
        self.stage = stage
        left = self.remaining()
        if left is not None and left <= 0:
            raise TimeLimitReached(f"the time limit of {self.options.time_limit:g} s was reached before the {stage} stage")

    @contextlib.contextmanager
    def limit_alarm(self) -> Iterator[None]:
        """In the main thread, interrupt a Python stage that runs past the limit (see :meth:`arm`)."""
        if self.deadline is None or threading.current_thread() is not threading.main_thread():
            yield
            return

        def overrun(*_: Any) -> None:
            raise TimeLimitReached(f"the time limit of {self.options.time_limit:g} s was reached during the {self.stage} stage")

        previous = signal.signal(signal.SIGALRM, overrun)
        self.alarm = True
        self.arm()
        try:
            yield
        finally:
            self.alarm = False
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)

    def arm(self, extra: float = 0.0) -> None:
        """Set the alarm ``LIMIT_MARGIN_S + extra`` seconds past the deadline.

        While the solver runs, ``extra`` is its grace: it stops by itself at the deadline and may
        still be writing its ``.sol``.
        """
        if self.alarm:
            signal.setitimer(signal.ITIMER_REAL, max(self.remaining(), 0.0) + LIMIT_MARGIN_S + extra)

    def timed(self, stage: str, work: Callable[[], Any], message: Callable[[Any], str]) -> Any:
        """Run one stage, record its time and report it.

        Stages that make the answer first check the limit; ``load`` and ``checks`` always run (the
        point the solver returned at its limit is checked too), bounded only by the alarm.
        """
        if stage in ("load", "checks"):
            self.stage = stage
        else:
            self.check_time(stage)
        t = time.perf_counter()
        value = work()
        seconds = time.perf_counter() - t
        self.add_time(stage, seconds)
        self.report(stage, message(value), seconds)
        return value

    def run(self, scenario: Scenario | str | os.PathLike) -> None:
        """Load, then solve in rounds until nothing is added, then check and plot.

        After each solve the next NLP gets both the interval pairs that came near and, where the
        polynomials fall short, refined evaluation points (the pairs carried to their pieces): one
        solve per round, not one for the pairs and another for the points.
        """
        sc = self.timed("load", lambda: scenario if isinstance(scenario, Scenario) else load(os.fspath(scenario)),
                        _load_line)
        self.plan = Plan.of(self.options, sc)
        self.sc = sc = self.plan.scenario
        guesses = self.timed("initial", lambda: initial_guesses(sc), lambda g: _initial_line(sc, g))
        self.initial_durations = {g.name: g.T for g in guesses}
        self.solver_path = solvers.find_solver(self.options.solver or sc.solver)
        self.profile = solvers.solver_profile(self.options.profile, self.solver_path)
        defaults = {**self.profile.trajectory_options, **(self.profile.rounds_options if self.plan.rounds else {})}
        given = {**sc.solver_options, **self.options.solver_options}
        self.solver_options = {**defaults, **given}
        self.warm_options = {**defaults, **self.profile.rounds_warm_options, **given}
        self.files.update({"nl": str(self.out / f"{sc.name}.nl"), "row": str(self.out / f"{sc.name}.row"),
                           "col": str(self.out / f"{sc.name}.col"), "sol": str(self.out / f"{sc.name}.sol"),
                           "log": str(self.out / f"{sc.name}.log")})
        eval_s, pairs = None, None
        if self.plan.rounds and sc.separation and len(sc.vehicles) > 1:
            skeleton = self.timed("build", lambda: problem.build(sc, pairs=np.zeros((0, 4))), _build_line)
            pairs = rounds.near_pairs(skeleton, guesses, rounds.candidates(skeleton), self.plan.initial_margin)
        previous: tuple[problem.Problem, Result] | None = None
        unrefined: tuple[problem.Problem, Result, list[Trajectory]] | None = None
        trajs = guesses
        while True:
            prob = self.timed("build", lambda: problem.build(sc, eval_s=eval_s, pairs=pairs), _build_line)
            start = None
            if previous is None:
                problem.initialise(prob, guesses)
            else:
                start = rounds.carry_over(*previous, prob, trajs)
            self.prob = prob
            self.solve_round(start)
            if not self.result.status.ok:
                if unrefined is not None and self.result.status.word != "limit":
                    self.refinement_failed(unrefined)
                break
            previous, trajs = (prob, self.result), self.trajs
            added = self.pairs_to_add(prob, trajs)
            more = bool(len(added)) and self.round < self.plan.max_rounds
            pairs = rounds.merge(prob.pairs, added) if more else prob.pairs
            refined = self.refinement(prob, trajs, pairs)
            if refined is not None:
                if unrefined is None:
                    unrefined = (prob, self.result, trajs)
                    self.kept_round = self.round
                    _move_files(self.out, sc.name, _kept_stub(self.round))
                eval_s, pairs = refined
            elif not more:
                break
        if self.kept_round is not None:
            _remove_files(self.out, _kept_stub(self.kept_round))
        self.finish_rounds()

    def refinement_failed(self, unrefined: tuple[problem.Problem, Result, list[Trajectory]]) -> None:
        """A refined NLP the solver could not solve: keep the solution from before refinement, which stays doubtful.

        Extra evaluation points only tighten the NLP, so this happens when the polynomials cannot
        be separated at all, e.g. when two vehicles start too close to avoid each other in
        continuous time although the paper's straight segments admit it.
        """
        self.refinement_note = (f"refinement pass {self.passes}: the refined NLP ended "
                                f"{self.result.status.word} ({self.result.message.splitlines()[0]}); "
                                f"the solution from before refinement is kept")
        self.report("refine", self.refinement_note, 0.0)
        self.prob, self.result, self.trajs = unrefined
        rejected = _move_files(self.out, self.sc.name, f"round{self.round}-refined")
        _move_files(self.out, _kept_stub(self.kept_round), self.sc.name)
        self.files.update({f"refined_attempt_{path.suffix[1:]}": str(path) for path in rejected})

    def solve_round(self, start: WarmStart | None) -> None:
        """Write, solve and read back one NLP, from the previous round's primal-dual point when there is one."""
        self.round += 1
        sc, prob = self.sc, self.prob
        nlmap = self.timed("write", lambda: solvers.write_for_solve(
            prob.model, self.out / sc.name, start, self.profile, self.options.binary,
            self.options.comments and not self.options.binary), lambda m: f"{m.nl_path} (round {self.round})")
        options = self.solver_options if start is None else self.warm_options
        self.result = self.run_solver(nlmap, options, start)
        attempts = 1
        retry = {**options, **self.profile.retry_options}
        if _worth_retrying(self.result) and retry != options:
            self.report("solve", f"round {self.round}: {_solve_line(self.result)}; again with "
                        + ", ".join(f"{k}={v}" for k, v in self.profile.retry_options.items()), self.result.times["solve"])
            self.result = self.run_solver(nlmap, retry, start)
            attempts = 2
        self.history.append({"round": self.round, "pairs_in_nlp": prob.n_pair_intervals,
                             "eval_points": int(sum(v.ne for v in prob.vehicles)), "status": self.result.status.word,
                             "iterations": self.result.iterations, "solver_time_s": self.result.solver_time_s,
                             "kkt_s": self.result.kkt_s, "attempts": attempts})
        self.report("solve", f"round {self.round}: {_solve_line(self.result)}", self.result.times["solve"])
        if self.result.status.word == "limit":
            self.limit = self.solver_limit()
        self.read_back()

    def solver_limit(self) -> dict[str, Any]:
        """What stopped a solve that ended at a limit: ``iterations`` (Ipopt's iteration limit, after
        the retry), ``time`` (the case's limit, which the solver was given as its own), or ``solver``
        (any other limit or stop: the solver's CPU-time limit, a wall-time limit of the user's, a
        signal the pipeline did not send; its message says which)."""
        entry = {"stage": "solve", "message": self.result.message}
        if self.result.solve_result_num == ITERATION_LIMIT:
            return {"kind": "iterations", **entry}
        if self.deadline is not None and self.remaining() <= 0:
            return {"kind": "time", "seconds": self.options.time_limit, **entry}
        return {"kind": "solver", **entry}

    def run_solver(self, nlmap: Any, options: dict[str, Any], start: WarmStart | None) -> Result:
        """The solver on the written NLP, with what is left of the time limit; its time and iterations count."""
        self.check_time("solve")
        self.arm(self.options.stop_grace)
        try:
            result = solvers.solve_written(self.prob.model, nlmap, self.solver_path, options, self.remaining(), start,
                                           self.options.log or False, self.profile, self.options.stop_grace)
        except SolverTimeoutError as exc:
            raise TimeLimitReached(f"the time limit of {self.options.time_limit:g} s was reached during the solve "
                                   f"stage, and the solver wrote no .sol") from exc
        finally:
            self.arm()
        self.add_time("solve", result.times["solve"])
        self.iterations += result.iterations or 0
        self.solver_time += result.solver_time_s or 0.0
        if result.kkt_s is not None:
            self.kkt_time = (self.kkt_time or 0.0) + result.kkt_s
        return result

    def pairs_to_add(self, prob: problem.Problem, trajs: list[Trajectory]) -> np.ndarray:
        """Interval pairs the solution brings near, and those left without a certificate (rounds only)."""
        if not self.plan.rounds or prob.zone is None:
            return np.zeros((0, 4), dtype=np.int64)
        self.certification, self.certified = rounds.certification(prob, trajs), (prob, trajs)
        near = rounds.near_pairs(prob, trajs, self.certification.outside, self.plan.margin)
        return rounds.merge(near, self.certification.uncertified)

    def refinement(self, prob: problem.Problem, trajs: list[Trajectory], pairs: np.ndarray) -> tuple[list[np.ndarray], np.ndarray] | None:
        """New evaluation points where the polynomials come too close, with the pairs carried over; None when done."""
        if not self.plan.refine or self.passes >= self.plan.max_passes:
            return None
        violations = checks.polynomial_violations(trajs, self.sc.separation, self.sc.obstacles,
                                                  self.sc.refinement.threshold)
        if not any(len(v) for v in violations.values()):
            return None
        self.passes += 1
        eval_s = refine.refine_eval_points(prob.eval_s, trajs, violations)
        return eval_s, rounds.remap_pairs(pairs, prob.eval_s, eval_s)

    def finish_rounds(self) -> None:
        """Certify the final NLP's left-out interval pairs (unless the last round already did, at
        the same point), then check and plot (when there is a point)."""
        done = self.certified is not None and self.certified[0] is self.prob and self.certified[1] is self.trajs
        if self.plan.rounds and self.prob.zone is not None and self.trajs and not done:
            self.certification = rounds.certification(self.prob, self.trajs)
        self.check_and_plot()

    def add_time(self, stage: str, seconds: float) -> None:
        self.times[stage] = self.times.get(stage, 0.0) + seconds

    def read_back(self) -> None:
        """Trajectories from the mapped ``.sol`` (the ``read`` stage includes reading the ``.sol`` itself)."""
        t = time.perf_counter()
        x_flat = self.result.x_flat
        usable = bool(x_flat.size) and bool(np.isfinite(x_flat).all())
        self.trajs = problem.trajectories(self.prob, self.result.value) if usable else []
        seconds = self.result.times["read"] + time.perf_counter() - t
        self.add_time("read", seconds)
        self.report("read", _read_line(self.trajs), seconds)

    def check_and_plot(self) -> None:
        if not self.trajs:
            self.report("checks", "skipped (no point to check)", 0.0)
            return
        self.found = self.timed("checks", lambda: check_all(self.sc, self.trajs), _checks_line)
        left = self.remaining()
        if self.options.plots and left is not None and left <= 0:
            self.report("plots", "skipped: the time limit has passed", 0.0)
        elif self.options.plots:
            figures = self.timed("plots", self.write_figures, lambda f: ", ".join(Path(p).name for p in f.values()))
            self.files.update(figures)

    def write_figures(self) -> dict[str, str]:
        """The PNG figures, the animated view ``animation.html`` and, with ``gif``, ``animation.gif``."""
        from modelgen.report import animation, plots

        sep = self.found["separation"]
        figures = plots.write_figures(self.sc, self.trajs, self.out, sep["pairs"] if sep else None)
        figures["animation"] = str(animation.write_animation(self.sc, self.trajs, self.out, sep))
        if self.options.gif:
            figures["gif"] = str(animation.write_gif(self.sc, self.trajs, self.out))
        return figures

    def limit_reached(self, message: str) -> None:
        """Record where the limit struck; whatever point was read back before it stays in the result."""
        if self.limit is None:
            self.limit = {"kind": "time", "seconds": self.options.time_limit, "stage": self.stage, "message": message}
        self.report("limit", message, time.perf_counter() - self.start)

    def doubtful(self, status: str) -> str:
        """``solved`` becomes ``solved_doubtful`` when a left-out interval pair has no certificate, or
        when refinement ran out of passes with the polynomials still closer than its threshold."""
        if status != "solved":
            return status
        if self.certification is not None and self.certification.n_uncertified:
            return "solved_doubtful"
        separation = (self.found or {}).get("separation")
        if self.plan.refine and separation and separation["min_ratio_poly"] < self.sc.refinement.threshold:
            return "solved_doubtful"
        return status

    def finish(self) -> ScenarioResult:
        """The ScenarioResult, with ``results.json`` written (or the temporary folder removed)."""
        sc, prob, res, cert = self.sc, self.prob, self.result, self.certification
        status = "limit" if self.limit else (res.status.word if res else "error")
        status = self.doubtful(status)
        if self.limit is not None and not self.trajs:
            self.limit["message"] += "; the solver returned no point" if res is not None else "; no point was computed"
        model = prob.model if prob is not None else None
        outcome = ScenarioResult(
            scenario=sc, status=status, solve_result_num=res.solve_result_num if res else None,
            message=res.message if res else (self.limit or {}).get("message", ""),
            objective_scaled=res.objective if res else None, iterations=self.iterations if res else None,
            solver_time_s=self.solver_time if res else None, times=self.times, trajectories=self.trajs,
            checks=self.found, files=dict(self.files), n_vars=model.n_vars if model else 0,
            n_cons=model.n_cons if model else 0, n_pair_intervals=prob.n_pair_intervals if prob else 0,
            solver=str(self.solver_path) if self.solver_path else None, solver_options=self.solver_options,
            wall_time_s=time.perf_counter() - self.start, limit=self.limit, result=res,
            avoidance=self.plan.mode if self.plan else "all", rounds=self.history, refinement_passes=self.passes,
            refinement_note=self.refinement_note,
            pairs_certified=None if cert is None else cert.proved + cert.certified,
            pairs_uncertified=None if cert is None else cert.n_uncertified,
            kkt_time_s=self.kkt_time if res else None, initial_durations=self.initial_durations)
        if self.temporary:
            shutil.rmtree(self.out, ignore_errors=True)
            outcome.files = {}
        else:
            outcome.files["results"] = str(self.out / "results.json")
            _write_json(self.out / "results.json", outcome.to_json())
        return outcome


def _worth_retrying(result: Result) -> bool:
    """A solve that ended without a solution for a reason other options may avoid: a failure, a
    local infeasibility, or Ipopt's iteration limit (not the wall-clock limit, which a retry could
    only reach again). Which options the retry changes, and why, is the profile's affair
    (:data:`modelgen.runner.PROFILES`).
    """
    return result.status.word in ("failure", "infeasible") or result.solve_result_num == ITERATION_LIMIT


def check_all(sc: Scenario, trajs: list[Trajectory]) -> dict[str, Any]:
    """The solver-independent checks: separation (several vehicles), obstacle incursion, re-integration."""
    return {
        "separation": checks.separation(trajs, sc.separation) if sc.separation and len(trajs) > 1 else None,
        "incursion": checks.obstacle_incursion(trajs, sc.obstacles),
        "reintegration": checks.reintegration_error(trajs),
    }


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


ROUND_FILES = (".nl", ".row", ".col", ".sol", ".log")


def _kept_stub(round_number: int) -> str:
    """Where the files of the answer from before refinement wait, in case a refined NLP fails."""
    return f"round{round_number}-unrefined"


def _move_files(folder: Path, old_stub: str, new_stub: str) -> list[Path]:
    """Rename a round's ``.nl``, ``.row``, ``.col``, ``.sol`` and log from one stub to another; the new paths."""
    moved = []
    for suffix in ROUND_FILES:
        source = folder / f"{old_stub}{suffix}"
        if source.exists():
            moved.append(source.replace(folder / f"{new_stub}{suffix}"))
    return moved


def _remove_files(folder: Path, stub: str) -> None:
    """Drop a set-aside round's files: a later answer replaced them."""
    for suffix in ROUND_FILES:
        (folder / f"{stub}{suffix}").unlink(missing_ok=True)


def _write_json(path: Path, content: dict[str, Any]) -> None:
    """Write ``results.json`` under a temporary name, then rename: never half a file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(content, indent=2) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _load_line(sc: Scenario) -> str:
    d = sc.discretisation
    return (f"{sc.name}: {len(sc.vehicles)} vehicle(s), {len(sc.obstacles)} obstacle(s); {d.elements} element(s) "
            f"x {d.nodes} {d.family.upper()} nodes, {d.eval_points} evaluation points")


def _build_line(prob: problem.Problem) -> str:
    m = prob.model
    return f"{m.n_vars} variables, {m.n_cons} constraints, {prob.n_pair_intervals} interval pairs"


def _initial_line(sc: Scenario, guesses: list[Trajectory]) -> str:
    return f"{sc.initial} guess, duals from it; durations " + _per_vehicle({g.name: g.T for g in guesses}, 2,
                                                                           "shortest", "longest")


def _solve_line(result: Result) -> str:
    first = result.message.splitlines()[0] if result.message else ""
    return f"{result.status.word}: {first}; {result.iterations} iterations, solver time {result.solver_time_s} s"


def _read_line(trajs: list[Trajectory]) -> str:
    if not trajs:
        return "the solver returned no point"
    return "finishing times " + _per_vehicle({tr.name: tr.tf for tr in trajs}, 3, "first", "last")


def _per_vehicle(values: dict[str, float], digits: int, low: str, high: str) -> str:
    """Every vehicle's value up to ``LISTED_VEHICLES`` vehicles, else the range and the vehicles at its
    ends, so that a progress line stays short at any size (``results.json`` keeps every value)."""
    if len(values) <= LISTED_VEHICLES:
        return ", ".join(f"{name} = {value:.{digits}f} s" for name, value in values.items())
    first, last = min(values, key=values.get), max(values, key=values.get)
    return (f"{values[first]:.{digits}f} to {values[last]:.{digits}f} s over {len(values)} vehicles "
            f"({low} {first}, {high} {last})")


def _checks_line(found: dict[str, Any]) -> str:
    sep, inc, rei = found["separation"], found["incursion"], found["reintegration"]
    text = f"separation ratio {sep['min_ratio']:.4f} (straight), {sep['min_ratio_poly']:.4f} (polynomial); " if sep else ""
    return (text + f"obstacle incursion {inc['max_incursion']:.2e} (straight), {inc['max_incursion_poly']:.2e} "
            f"(polynomial); re-integration error {rei['max_relative_error']:.2e}")


def _trajectory_json(tr: Trajectory) -> dict[str, Any]:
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
    """Non-finite floats become None (JSON has no inf/nan); numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
