"""Sweeps: many trajectory scenarios solved on a Dask cluster, each case recorded once, resumable.

A spec is a folder of scenario files, or a sweep file: a generator with its seeds, or a base
scenario with a grid of field values (``modelgen/scenarios/README.md``, "Sweep files"). Every case
has an identity, its name plus a hash of its scenario mapping; ``DIR/sweep.jsonl`` gets one line
per identity as soon as the case ends, written by the client only, so a re-run in the same folder
solves only the cases that are new or changed. Each case runs :func:`solve_scenario` in a Dask
worker (one thread per worker), writing its files under ``DIR/cases/<name>/``. At the end
``DIR/sweep.json`` and ``DIR/report.html`` summarise every case of the spec.

In pipeline order: :mod:`.spec` reads the cases, :mod:`.run` solves them on Dask and keeps the
journal, :mod:`.summary` adds up the records, and :mod:`modelgen.report.sweep` writes the report.
"""
from modelgen.sweep.run import JOURNAL, run_sweep
from modelgen.sweep.spec import Case, load_cases
from modelgen.sweep.summary import SOLVED, SweepSummary

__all__ = ["JOURNAL", "SOLVED", "Case", "SweepSummary", "load_cases", "run_sweep"]
