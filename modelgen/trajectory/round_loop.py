"""A scenario's NLPs, one round after another: each round a value, the next made from the last.

A round is one NLP (its interval pairs and evaluation points, :class:`RoundInputs`), solved by one
attempt or two (the second with the retry options), read back to trajectories and judged
(:class:`Verdict`): which interval pairs its point brings near or leaves without a certificate
(avoidance in rounds), and, where the polynomials come too close, new evaluation points
(refinement). :func:`next_inputs` makes the next round's inputs from the rounds so far, or says
that the last one is the answer. Every stage here runs under the case's :class:`StageClock`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from modelgen import solvers
from modelgen.errors import SolverTimeoutError
from modelgen.nl.nlmap import NLMap
from modelgen.result import ITERATION_LIMIT, Result, WarmStart
from modelgen.runner import SolverProfile
from modelgen.trajectory import checks, problem, refine, rounds
from modelgen.trajectory.scenario import Scenario
from modelgen.trajectory.solution import Trajectory
from modelgen.trajectory.stage_lines import build_line, certify_line, read_line, refine_line, solve_line
from modelgen.trajectory.solver_settings import TrajectorySettings, settings_for
from modelgen.trajectory.stage_clock import StageClock, TimeLimitReached

NO_PAIRS = np.zeros((0, 4), dtype=np.int64)
ROUND_FILES = (".nl", ".row", ".col", ".sol", ".log")


@dataclass(frozen=True)
class RoundPlan:
    """How the rounds of one scenario go: avoidance in rounds or all pairs at once, and refinement."""

    in_rounds: bool
    initial_margin: float
    margin: float
    max_rounds: int
    refine: bool
    max_passes: int
    threshold: float
    fixed: frozenset[int] = frozenset()


@dataclass(frozen=True)
class SolverSetup:
    """The solver of a case and where its options come from (see :mod:`solver_settings`)."""

    path: Path
    profile: SolverProfile
    given: dict[str, Any]
    in_rounds: bool

    @property
    def settings(self) -> TrajectorySettings:
        return settings_for(self.profile)

    def options(self, warm: bool) -> dict[str, Any]:
        """The options of an NLP started from the initial guess, or from the previous NLP's point."""
        return self.settings.for_solve(self.in_rounds, warm, self.given)


@dataclass(frozen=True)
class WriteSettings:
    """Where and how a round's files are written, and where the solver's log goes."""

    folder: Path
    name: str
    binary: bool
    comments: bool
    log: TextIO | None
    stop_grace: float

    @property
    def stub(self) -> Path:
        return self.folder / self.name


@dataclass(frozen=True)
class RoundInputs:
    """What one NLP holds: each vehicle's evaluation points (None: the uniform ones), the interval
    pairs (None: all of them), and the round whose primal-dual point starts it (None: the guess)."""

    eval_s: list[np.ndarray] | None
    pairs: np.ndarray | None
    previous: Round | None = None


@dataclass(frozen=True)
class Attempt:
    """One run of the solver on a round's NLP: the options it got and what it returned."""

    options: dict[str, Any]
    result: Result


@dataclass(frozen=True)
class Verdict:
    """What a solved round says of the next: the certification of the pairs left out (rounds only),
    the pairs to add, and refined evaluation points with the pairs carried to them (or None)."""

    certification: rounds.Certification | None
    added: np.ndarray
    refined: tuple[list[np.ndarray], np.ndarray] | None


@dataclass(frozen=True)
class Round:
    """One NLP and what became of it; ``trajectories`` is None until its point is read back."""

    number: int
    inputs: RoundInputs
    problem: problem.Problem
    attempts: tuple[Attempt, ...]
    limit: dict[str, Any] | None = None
    trajectories: list[Trajectory] | None = None
    verdict: Verdict | None = None

    @property
    def result(self) -> Result:
        return self.attempts[-1].result

    @property
    def solved(self) -> bool:
        return self.result.status.ok

    def record(self) -> dict[str, Any]:
        """The round's entry in ``results.json``."""
        result = self.result
        return {"round": self.number, "pairs_in_nlp": self.problem.n_pair_intervals,
                "eval_points": int(sum(v.ne for v in self.problem.vehicles)), "status": result.status.word,
                "iterations": result.iterations, "solver_time_s": result.solver_time_s, "kkt_s": result.kkt_s,
                "attempts": len(self.attempts), "solver_stats": [a.result.stats for a in self.attempts]}


@dataclass
class RoundLog:
    """The rounds of a case as they come, and every attempt (those of a round cut short included):
    what a time limit leaves behind, whichever stage it strikes in."""

    rounds: list[Round] = field(default_factory=list)
    attempts: list[Attempt] = field(default_factory=list)

    @property
    def read(self) -> list[Round]:
        """The rounds whose point was read back."""
        return [r for r in self.rounds if r.trajectories is not None]


def first_inputs(clock: StageClock, sc: Scenario, plan: RoundPlan, guesses: list[Trajectory]) -> RoundInputs:
    """The first NLP: every interval pair, or in rounds those the initial guesses bring near."""
    if not plan.in_rounds:
        return RoundInputs(None, None)
    skeleton = clock.timed("build", lambda: problem.build(sc, pairs=NO_PAIRS, fixed=plan.fixed), build_line)
    return RoundInputs(None, rounds.near_pairs(skeleton, guesses, plan.initial_margin))


def build_round(clock: StageClock, sc: Scenario, plan: RoundPlan, inputs: RoundInputs,
                guesses: list[Trajectory]) -> tuple[problem.Problem, WarmStart | None]:
    """The round's NLP, started from the guesses or from the previous round's primal-dual point;
    the vehicles the plan fixes fly their given trajectories. The ``build`` stage's time includes the start point."""
    prob = clock.timed("build", lambda: problem.build(sc, eval_s=inputs.eval_s, pairs=inputs.pairs, fixed=plan.fixed),
                       build_line)
    started = time.perf_counter()
    previous = inputs.previous
    if previous is None:
        problem.initialise(prob, guesses, separating=plan.in_rounds)
        start = None
    else:
        start = rounds.carry_over(previous.problem, previous.result, prob, previous.trajectories)
    problem.fix_vehicles(prob)
    clock.add_time("build", time.perf_counter() - started)
    return prob, start


def write_round(clock: StageClock, number: int, prob: problem.Problem, start: WarmStart | None,
                solver: SolverSetup, files: WriteSettings) -> NLMap:
    """The round's ``.nl`` (with ``.row``/``.col``), warm-start suffixes included."""
    return clock.timed("write", lambda: solvers.write_for_solve(prob.model, files.stub, start, solver.profile, files.binary,
                                                                files.comments and not files.binary),
                       lambda m: f"{m.nl_path} (round {number})")


def solve_attempts(clock: StageClock, number: int, prob: problem.Problem, nlmap: NLMap, start: WarmStart | None,
                   solver: SolverSetup, files: WriteSettings, log: RoundLog) -> tuple[Attempt, ...]:
    """One attempt, and a second with the retry options when the first ended without a solution for
    a reason other options may avoid (:func:`worth_retrying`)."""
    options = solver.options(warm=start is not None)
    first = run_attempt(clock, prob, nlmap, start, solver, files, options, log)
    retry = {**options, **solver.settings.retry}
    if not worth_retrying(first.result) or retry == options:
        return (first,)
    clock.report("solve", f"round {number}: {solve_line(first.result)}; again with "
                 + ", ".join(f"{k}={v}" for k, v in solver.settings.retry.items()), first.result.times["solve"])
    return first, run_attempt(clock, prob, nlmap, start, solver, files, retry, log)


def run_attempt(clock: StageClock, prob: problem.Problem, nlmap: NLMap, start: WarmStart | None, solver: SolverSetup,
                files: WriteSettings, options: dict[str, Any], log: RoundLog) -> Attempt:
    """The solver on the written NLP, with what is left of the time limit as its own."""
    clock.check_time("solve")
    clock.arm(files.stop_grace)
    try:
        result = solvers.solve_written(prob.model, nlmap, solver.path, options, clock.remaining(), start,
                                       files.log or False, solver.profile, files.stop_grace)
    except SolverTimeoutError as exc:
        raise TimeLimitReached(f"the time limit of {clock.time_limit:g} s was reached during the solve "
                               f"stage, and the solver wrote no .sol") from exc
    finally:
        clock.arm()
    clock.add_time("solve", result.times["solve"])
    attempt = Attempt(options, result)
    log.attempts.append(attempt)
    return attempt


def solver_limit(clock: StageClock, result: Result) -> dict[str, Any] | None:
    """What stopped a solve that ended at a limit: ``iterations`` (Ipopt's iteration limit, after
    the retry), ``time`` (the case's limit, which the solver was given as its own), or ``solver``
    (any other limit or stop: the solver's CPU-time limit, a wall-time limit of the user's, a
    signal the pipeline did not send; its message says which); None for any other status."""
    if result.status.word != "limit":
        return None
    entry = {"stage": "solve", "message": result.message}
    if result.solve_result_num == ITERATION_LIMIT:
        return {"kind": "iterations", **entry}
    if clock.past_deadline():
        return {"kind": "time", "seconds": clock.time_limit, **entry}
    return {"kind": "solver", **entry}


def worth_retrying(result: Result) -> bool:
    """A solve that ended without a solution for a reason other options may avoid: a failure, a
    local infeasibility, or Ipopt's iteration limit (not the wall-clock limit, which a retry could
    only reach again). Which options the retry changes is the solver settings' affair.
    """
    return result.status.word in ("failure", "infeasible") or result.solve_result_num == ITERATION_LIMIT


def read_round(clock: StageClock, prob: problem.Problem, result: Result) -> list[Trajectory]:
    """Trajectories from the mapped ``.sol`` (the ``read`` stage includes reading the ``.sol`` itself);
    none when the solver returned no usable point."""
    start = clock.elapsed()
    x_flat = result.x_flat
    usable = bool(x_flat.size) and bool(np.isfinite(x_flat).all())
    trajs = problem.trajectories(prob, result.value) if usable else []
    seconds = result.times["read"] + clock.elapsed() - start
    clock.add_time("read", seconds)
    clock.report("read", read_line(trajs), seconds)
    return trajs


def judge(clock: StageClock, sc: Scenario, plan: RoundPlan, solved: Round, passes_done: int) -> Verdict:
    """The pairs a solved round's point brings near or leaves uncertified (the ``certify`` stage),
    and refined evaluation points where its polynomials come closer than the threshold while passes
    are left (the ``refine`` stage)."""
    prob, trajs = solved.problem, solved.trajectories
    certification, added = None, NO_PAIRS
    if plan.in_rounds and prob.zone is not None:
        certification, added = clock.timed("certify", lambda: _certified_and_near(prob, trajs, plan.margin),
                                           lambda found: certify_line(*found))
    refined = None
    if plan.refine and passes_done < plan.max_passes:
        pairs = rounds.merge(prob.pairs, added) if _room_for_more(plan, solved, added) else prob.pairs
        refined = clock.timed("refine", lambda: _refined(sc, plan, prob, trajs, pairs),
                              lambda found: refine_line(prob, found))
    return Verdict(certification, added, refined)


def _certified_and_near(prob: problem.Problem, trajs: list[Trajectory],
                        margin: float) -> tuple[rounds.Certification, np.ndarray]:
    """The certification of the pairs left out, and those to add: near ones and uncertified ones."""
    certification = rounds.certification(prob, trajs)
    near = rounds.near_pairs(prob, trajs, margin)
    return certification, rounds.merge(near, certification.uncertified)


def _refined(sc: Scenario, plan: RoundPlan, prob: problem.Problem, trajs: list[Trajectory],
             pairs: np.ndarray) -> tuple[list[np.ndarray], np.ndarray] | None:
    """New evaluation points where the polynomials fall short, with ``pairs`` carried to them; None when none do."""
    violations = checks.polynomial_violations(trajs, sc.separation, sc.obstacles, plan.threshold)
    if not any(len(v) for v in violations.values()):
        return None
    eval_s = refine.refine_eval_points(prob.eval_s, trajs, violations)
    return eval_s, rounds.remap_pairs(pairs, prob.eval_s, eval_s)


def _room_for_more(plan: RoundPlan, solved: Round, added: np.ndarray) -> bool:
    return bool(len(added)) and solved.number < plan.max_rounds


def next_inputs(plan: RoundPlan, judged: Round) -> RoundInputs | None:
    """The next NLP after a judged round: refined points (with its pairs carried to them), or its
    pairs with those added; None when neither changes, so that the judged round is the answer."""
    verdict = judged.verdict
    if verdict.refined is not None:
        eval_s, pairs = verdict.refined
        return RoundInputs(eval_s, pairs, judged)
    if _room_for_more(plan, judged, verdict.added):
        return RoundInputs(judged.inputs.eval_s, rounds.merge(judged.problem.pairs, verdict.added), judged)
    return None


def refinement_passes(log: RoundLog) -> int:
    """Rounds whose verdict refined the evaluation points."""
    return sum(r.verdict is not None and r.verdict.refined is not None for r in log.rounds)


def first_refined(log: RoundLog) -> Round | None:
    """The round whose verdict first refined the evaluation points: the answer kept should a refined NLP fail."""
    return next((r for r in log.rounds if r.verdict is not None and r.verdict.refined is not None), None)


def solve_round(clock: StageClock, sc: Scenario, plan: RoundPlan, number: int, inputs: RoundInputs,
                guesses: list[Trajectory], solver: SolverSetup, files: WriteSettings, log: RoundLog) -> Round:
    """Build, write, solve and read back one round; it joins ``log`` as soon as it has a result."""
    prob, start = build_round(clock, sc, plan, inputs, guesses)
    nlmap = write_round(clock, number, prob, start, solver, files)
    attempts = solve_attempts(clock, number, prob, nlmap, start, solver, files, log)
    solved = Round(number, inputs, prob, attempts, solver_limit(clock, attempts[-1].result))
    log.rounds.append(solved)
    clock.report("solve", f"round {number}: {solve_line(solved.result)}", solved.result.times["solve"])
    solved = replace(solved, trajectories=read_round(clock, prob, solved.result))
    log.rounds[-1] = solved
    return solved


def run_rounds(clock: StageClock, sc: Scenario, plan: RoundPlan, guesses: list[Trajectory], solver: SolverSetup,
               files: WriteSettings, log: RoundLog) -> None:
    """Solve round after round until a round changes nothing or ends without a solution; the
    rounds land in ``log``. A refinement sets the unrefined answer's files aside, to be dropped
    once a refined round is solved or restored should the refined NLP fail (:func:`settle`)."""
    inputs = first_inputs(clock, sc, plan, guesses)
    while inputs is not None:
        solved = solve_round(clock, sc, plan, len(log.rounds) + 1, inputs, guesses, solver, files, log)
        if not solved.solved:
            return
        judged = replace(solved, verdict=judge(clock, sc, plan, solved, refinement_passes(log)))
        log.rounds[-1] = judged
        if judged.verdict.refined is not None and first_refined(log) is judged:
            move_files(files.folder, files.name, kept_stub(judged.number))
        inputs = next_inputs(plan, judged)


@dataclass(frozen=True)
class Answer:
    """The round whose point is reported, and what became of a refined NLP that failed (if one did)."""

    round: Round
    refinement_note: str | None = None
    rejected_files: dict[str, str] = field(default_factory=dict)


def settle(clock: StageClock, log: RoundLog, files: WriteSettings) -> Answer:
    """The answer once the rounds are over, with its files under the scenario's name.

    A refined NLP that the solver could not solve (for a reason other than a limit) leaves the
    solution from before refinement as the answer, and keeps its own files as ``roundN-refined.*``.
    Extra evaluation points only tighten the NLP, so this happens when the polynomials cannot be
    separated at all, e.g. when two vehicles start too close to avoid each other in continuous
    time although the paper's straight segments admit it.
    """
    last, kept = log.rounds[-1], first_refined(log)
    if kept is None:
        return Answer(last)
    if last.solved or last.result.status.word == "limit":
        remove_files(files.folder, kept_stub(kept.number))
        return Answer(last)
    note = (f"refinement pass {refinement_passes(log)}: the refined NLP ended {last.result.status.word} "
            f"({last.result.message.splitlines()[0]}); the solution from before refinement is kept")
    clock.report("refine", note, 0.0)
    rejected = move_files(files.folder, files.name, f"round{last.number}-refined")
    move_files(files.folder, kept_stub(kept.number), files.name)
    return Answer(kept, note, {f"refined_attempt_{path.suffix[1:]}": str(path) for path in rejected})


def kept_stub(round_number: int) -> str:
    """Where the files of the answer from before refinement wait, in case a refined NLP fails."""
    return f"round{round_number}-unrefined"


def move_files(folder: Path, old_stub: str, new_stub: str) -> list[Path]:
    """Rename a round's ``.nl``, ``.row``, ``.col``, ``.sol`` and log from one stub to another; the new paths."""
    moved = []
    for suffix in ROUND_FILES:
        source = folder / f"{old_stub}{suffix}"
        if source.exists():
            moved.append(source.replace(folder / f"{new_stub}{suffix}"))
    return moved


def remove_files(folder: Path, stub: str) -> None:
    """Drop a set-aside round's files: a later answer replaced them."""
    for suffix in ROUND_FILES:
        (folder / f"{stub}{suffix}").unlink(missing_ok=True)


