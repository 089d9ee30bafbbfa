"""Running a sweep on Dask: each case solved in a worker, recorded once in ``DIR/sweep.jsonl`` as it ends.

The journal is written by the client only, so a re-run in the same folder solves only the cases
that are new or changed. Each case runs :func:`solve_scenario` in a Dask worker (one thread per
worker), writing its files under ``DIR/cases/<name>/``.
"""
from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import signal
import sys
import threading
import time
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from modelgen.errors import ModelgenError
from modelgen.report.figures import ScenarioFigures
from modelgen.report.sweep import write_summary
from modelgen.runner import STOP_GRACE_S
from modelgen.sweep.spec import Case, load_cases
from modelgen.sweep.summary import SOLVED, SweepSummary, succeeded, summarise
from modelgen.trajectory.pipeline import SolveOptions, solve_scenario
from modelgen.trajectory.scenario import parse

JOURNAL, CASES = "sweep.jsonl", "cases"
EVENT_TOPIC = "modelgen-sweep"
HARD_MARGIN_S = 10.0  # past the case's limit and the solver's grace, the client gives up on a case
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
POLL_S = 0.1
PLAIN_EVERY_S = 10.0  # progress lines in a log file
QUIET = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
         "distributed.worker.memory.monitor-interval": "1s", "distributed.admin.system-monitor.interval": "2s"}


@dataclass(frozen=True)
class Settings:
    """How every case of a sweep is solved."""

    out_dir: str
    timeout: float | None = None
    keep_files: bool = False
    solver: str | None = None
    profile: str | None = None
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    stop_grace: float = STOP_GRACE_S

    def options(self, folder: Path) -> SolveOptions:
        return SolveOptions(solver=self.solver, solver_options=dict(self.solver_options), profile=self.profile,
                            time_limit=self.timeout, stop_grace=self.stop_grace, out_dir=folder,
                            figures=ScenarioFigures() if self.keep_files else None, comments=self.keep_files)

    @property
    def hard_limit(self) -> float | None:
        """Seconds after its start at which the client stops waiting for a case."""
        return None if self.timeout is None else self.timeout + self.stop_grace + HARD_MARGIN_S


# ---------------------------------------------------------------------------------------------- a case

def solve_case(case: Case, settings: Settings) -> dict[str, Any]:
    """In a worker: solve one case into ``DIR/cases/<name>/`` and return its record for ``sweep.jsonl``.

    A case that fails with a modelgen error (scenario, solver) is a record with status ``error``;
    anything else is raised, for Dask to retry.
    """
    from distributed import get_worker

    worker = get_worker()
    worker.log_event(EVENT_TOPIC, {"identity": case.identity, "worker": worker.address})
    folder = Path(settings.out_dir) / CASES / case.name
    shutil.rmtree(folder, ignore_errors=True)
    try:
        outcome = solve_scenario(parse(case.raw, case.source, case.name), settings.options(folder)).to_json()
    except ModelgenError as exc:
        return case_record(case, {"status": "error", "message": str(exc)}, worker.address)
    return case_record(case, outcome, worker.address)


def case_record(case: Case, outcome: Mapping[str, Any], worker: str | None = None) -> dict[str, Any]:
    """A line of ``sweep.jsonl``: the case, and what its ``results.json`` (or its error) says."""
    keys = ("status", "message", "iterations", "solver_time_s", "pipeline_time_s", "wall_time_s",
            "min_separation_ratio", "min_separation_ratio_poly", "finishing_times", "pairs_uncertified")
    record = {"identity": case.identity, "name": case.name, "source": case.source, "parameters": case.parameters,
              **{key: outcome.get(key) for key in keys}, "worker": worker}
    record["succeeded"] = succeeded(record)
    return record


def _warm_up(own_cluster: bool) -> None:
    """Import the pipeline in a worker before the first case, so that no case pays for it; in the
    sweep's own cluster, a Ctrl-C in the terminal ends the worker at once from now on, with the sweep
    (its start held SIGINT off, see ``_ctrl_c_held``; its solvers die with it)."""
    import modelgen.trajectory.pipeline  # noqa: F401

    if own_cluster and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


# ---------------------------------------------------------------------------------------------- journal

class Journal:
    """``DIR/sweep.jsonl``: one line per finished case, appended and flushed as it ends; one per identity.

    A line cut short by a crash is skipped on reading; the first record of an identity wins.
    """

    def __init__(self, path: Path):
        self.path = path
        self.records: dict[str, dict[str, Any]] = {}
        text = path.read_text(encoding="utf-8") if path.exists() else ""
        for line in text.splitlines():
            with contextlib.suppress(ValueError):
                record = json.loads(line)
                self.records.setdefault(record["identity"], record)
        self.stream = path.open("a", encoding="utf-8")
        if text and not text.endswith("\n"):
            self.stream.write("\n")

    def add(self, record: dict[str, Any]) -> bool:
        """Append ``record`` unless its identity is recorded already; True when it was added."""
        if record["identity"] in self.records:
            return False
        self.stream.write(json.dumps(record) + "\n")
        self.stream.flush()
        os.fsync(self.stream.fileno())
        self.records[record["identity"]] = record
        return True

    def close(self) -> None:
        self.stream.close()


# ---------------------------------------------------------------------------------------------- cluster

@contextlib.contextmanager
def connect(workers: int | None = None, scheduler: str | None = None, retries: int = 2,
            dashboard: bool = False) -> Iterator[Any]:
    """A Dask client: on the running cluster at ``scheduler``, else on a new LocalCluster.

    The LocalCluster has ``workers`` processes (default: the cores) of one thread and one BLAS
    thread each, under nannies that replace a worker that dies; its scheduler retries the case of a
    dead worker ``retries`` times (``distributed.scheduler.allowed-failures``). A case is one call
    of about a second, so the cluster's own upkeep is slowed to match (``QUIET``): workers do not
    sample their stacks, and the event-loop tick and memory and system monitors run once a second
    or less, which took a tenth of a second of CPU per case from the solves. Everything it opens
    listens on 127.0.0.1 only; its dashboard is there with ``dashboard``, and off otherwise.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise ModelgenError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
        with client:
            yield client
        return
    with contextlib.ExitStack() as stack:
        with _ctrl_c_held(), dask.config.set({"distributed.scheduler.allowed-failures": retries, **QUIET}):
            # the scheduler serves HTTP (health, metrics) even without its dashboard: on a free port of 127.0.0.1
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": dashboard}, silence_logs=logging.ERROR,
                env=BLAS_ENV))
        client = stack.enter_context(Client(cluster))
        if dashboard:
            print(f"modelgen: the sweep's dashboard is at {client.dashboard_link}", file=sys.stderr)
        try:
            yield client
        except KeyboardInterrupt:
            # the cluster is closed in the middle of its work: what its parts say of that is no news
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            raise


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """SIGINT blocked while a LocalCluster starts, so that a Ctrl-C then arrives once it can be closed.

    The cluster's threads and its worker processes, started meanwhile, inherit the block: a Ctrl-C
    in the terminal reaches the sweep alone, which shuts them down, instead of tracebacks from workers
    caught in their imports. Once warm the workers take SIGINT again (``_warm_up``), and solvers
    always do (``runner._prepare_child``). Multiprocessing's resource tracker is started first:
    starting it unblocks SIGINT in its thread.
    Python runs signal handlers in the main thread only; in another thread the cluster starts as before.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class _Runner:
    """The client's side of a sweep: submits the cases, records each once as it ends, shows progress."""

    def __init__(self, client: Any, journal: Journal, settings: Settings, retries: int, stream: TextIO | None,
                 external: bool):
        self.client, self.journal, self.settings, self.retries = client, journal, settings, retries
        self.stream, self.external = stream, external
        self.started: dict[str, tuple[float, str]] = {}
        self.pending: dict[str, tuple[Any, Case]] = {}
        self.keys: dict[str, str] = {}
        self.total = self.done = self.failed = self.before = 0
        self.start = time.perf_counter()
        self.shown = 0.0
        self.terminal = stream is not None and stream.isatty()

    def run(self, cases: list[Case], total: int, done: int, failed: int) -> float:
        """Solve ``cases`` (of ``total`` in the spec, ``done`` before); the seconds it took."""
        from distributed import as_completed

        self.total, self.done, self.failed, self.before = total, done, failed, done
        self.client.run(_warm_up, not self.external)
        self.client.subscribe_topic(EVENT_TOPIC, self.on_event)
        token = uuid.uuid4().hex[:8]
        self.start = time.perf_counter()
        try:
            for case in cases:
                future = self.client.submit(solve_case, case, self.settings, key=f"{case.name}-{token}",
                                            retries=self.retries, pure=False)
                self.pending[case.identity] = (future, case)
                self.keys[future.key] = case.identity
            finished = as_completed([future for future, _ in self.pending.values()])
            while self.pending:
                batch = finished.next_batch(block=False)
                for future in batch:
                    self.collect(future)
                self.enforce_limits()
                if self.pending:
                    self.show()
                if not batch:
                    time.sleep(POLL_S)
        except BaseException:
            self.abandon()
            raise
        finally:
            self.client.unsubscribe_topic(EVENT_TOPIC)
            self.show(final=True)
        return time.perf_counter() - self.start

    def on_event(self, event: tuple[float, dict[str, Any]]) -> None:
        """A worker started a case (again, after a retry): note when and where."""
        message = event[1]
        self.started[message["identity"]] = (time.perf_counter(), message["worker"])

    def collect(self, future: Any) -> None:
        identity = self.keys.get(future.key)
        if identity not in self.pending or future.status == "cancelled":
            return
        _, case = self.pending[identity]
        if future.status == "finished":
            self.record(future.result())
        else:
            error = future.exception()
            self.record(case_record(case, {"status": "error", "message": _describe(error, self.retries)}))

    def record(self, record: dict[str, Any]) -> None:
        self.pending.pop(record["identity"], None)
        self.started.pop(record["identity"], None)
        if self.journal.add(record):
            self.done += 1
            self.failed += record["status"] not in SOLVED

    def enforce_limits(self) -> None:
        """A case past its hard limit is recorded as ``limit``, and its worker restarted to stop it."""
        limit = self.settings.hard_limit
        if limit is None:
            return
        now = time.perf_counter()
        for identity, (since, worker) in list(self.started.items()):
            if identity not in self.pending or now - since < limit:
                continue
            future, case = self.pending[identity]
            future.cancel()
            self.record(case_record(case, {"status": "limit", "message": (
                f"no answer from worker {worker} {limit:g} s after the case started (time limit "
                f"{self.settings.timeout:g} s); the worker was restarted")}, worker))
            self.client.restart_workers([worker], timeout=60, raise_for_error=False)

    def abandon(self) -> None:
        """On an interruption: cancel what is left; on a shared cluster restart the workers running our cases."""
        running = {worker for identity, (_, worker) in self.started.items() if identity in self.pending}
        self.client.cancel([future for future, _ in self.pending.values()])
        if self.external and running:
            self.client.restart_workers(sorted(running), timeout=60, raise_for_error=False)

    def show(self, final: bool = False) -> None:
        """One progress line: done / failed / running and the time left; on a terminal redrawn with
        ``\\r`` four times a second, elsewhere (a log file) a line of its own every ``PLAIN_EVERY_S``."""
        now = time.perf_counter()
        if self.stream is None or (not final and now - self.shown < (0.25 if self.terminal else PLAIN_EVERY_S)):
            return
        self.shown = now
        finished_here = self.done - self.before
        left = len(self.pending) * (now - self.start) / finished_here if finished_here else None
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        running = sum(identity in self.pending for identity in self.started)
        line = (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} done, {self.failed} failed, "
                f"{running} running, {_clock(left)} left")
        self.stream.write((f"\r{line:<90}" + ("\n" if final else "")) if self.terminal else line + "\n")
        self.stream.flush()


def _describe(error: BaseException, retries: int) -> str:
    from distributed import KilledWorker

    if isinstance(error, KilledWorker):
        return f"the workers running this case died, {retries + 1} times: {error}"
    return f"{type(error).__name__}: {error}"


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    minutes, secs = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes:02d}:{secs:02d}"


# ---------------------------------------------------------------------------------------------- sweep

def run_sweep(spec: str | os.PathLike, out_dir: str | os.PathLike, workers: int | None = None,
              scheduler: str | None = None, timeout: float | None = None, retries: int = 2,
              keep_files: bool = False, progress: bool = True, solver: str | os.PathLike | None = None,
              profile: str | None = None, solver_options: Mapping[str, Any] | None = None,
              stop_grace: float = STOP_GRACE_S, dashboard: bool = False) -> SweepSummary:
    """Solve every case of ``spec`` not yet recorded in ``out_dir``, then write ``sweep.json`` and ``report.html``.

    ``workers``: processes of a new LocalCluster (default: the cores); ``scheduler``: the address
    of a running cluster instead; ``timeout``: wall seconds per case (the whole pipeline);
    ``retries``: attempts after a failure or a dead worker; ``keep_files``: plots and a commented
    ``.nl`` per case; ``progress``: a progress line on stderr; ``solver``, ``profile``,
    ``solver_options``, ``stop_grace``: as in :class:`SolveOptions`; ``dashboard``: the LocalCluster's
    Dask dashboard, on 127.0.0.1. Ctrl-C stops the cases left and keeps those done; the next run resumes.
    """
    cases = load_cases(spec)
    out = Path(out_dir).expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)
    settings = Settings(str(out), timeout, keep_files, None if solver is None else os.fspath(solver), profile,
                        dict(solver_options or {}), stop_grace)
    journal = Journal(out / JOURNAL)
    run = {"ran": 0, "elapsed_s": 0.0, "cases_per_s": None, "workers": 0}
    try:
        for case in cases:
            if case.error is not None:
                journal.add(case_record(case, {"status": "error", "message": case.error}))
        todo = [case for case in cases if case.identity not in journal.records]
        if todo:
            with connect(workers, scheduler, retries, dashboard) as client:
                run["workers"] = len(client.scheduler_info()["workers"])
                known = [journal.records[c.identity] for c in cases if c.identity in journal.records]
                runner = _Runner(client, journal, settings, retries, sys.stderr if progress else None,
                                 external=bool(scheduler))
                try:
                    run["elapsed_s"] = runner.run(todo, len(cases), len(known),
                                                  sum(r["status"] not in SOLVED for r in known))
                finally:
                    run["ran"] = sum(case.identity in journal.records for case in todo)
        run["cases_per_s"] = run["ran"] / run["elapsed_s"] if run["elapsed_s"] else None
    finally:
        journal.close()
        summary = summarise(cases, journal.records, run)
        write_summary(summary, out)
    return summary
