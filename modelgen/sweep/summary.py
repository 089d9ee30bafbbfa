"""What the records of a sweep add up to, as data: which cases succeeded, totals, success by parameter.

``modelgen.report.sweep`` renders it (the terminal table, ``report.html``).
"""
from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modelgen.sweep.spec import Case

SOLVED = ("solved", "solved_doubtful")
SEPARATION_TOLERANCE, POLY_THRESHOLD = 1e-6, 0.99


def succeeded(record: Mapping[str, Any]) -> bool:
    """Solved, and separated by the checks that do not trust the solver (straight and polynomial)."""
    straight, poly = record.get("min_separation_ratio"), record.get("min_separation_ratio_poly")
    return (record.get("status") == "solved" and straight is not None and straight >= 1 - SEPARATION_TOLERANCE
            and poly is not None and poly >= POLY_THRESHOLD)


@dataclass
class SweepSummary:
    """Every case of the spec with its record, totals, success by parameter, and this run's throughput."""

    cases: list[dict[str, Any]]
    totals: dict[str, Any]
    by_parameter: dict[str, list[dict[str, Any]]]
    run: dict[str, Any]
    files: dict[str, str] = field(default_factory=dict)
    poly_threshold: float = POLY_THRESHOLD

    def to_json(self) -> dict[str, Any]:
        """The content of ``sweep.json``."""
        return {"cases": self.cases, "totals": self.totals, "by_parameter": self.by_parameter, "run": self.run}

    @property
    def failed_cases(self) -> list[dict[str, Any]]:
        """The records of the cases that were not solved."""
        return [c for c in self.cases if c["status"] not in SOLVED]


def summarise(cases: Sequence[Case], records: Mapping[str, dict[str, Any]], run: dict[str, Any]) -> SweepSummary:
    """Totals and success by parameter over the spec's cases that have a record."""
    rows = [records[case.identity] for case in cases if case.identity in records]
    statuses = Counter(row["status"] for row in rows)
    good = sum(row["succeeded"] for row in rows)
    totals = {
        "cases": len(cases), "recorded": len(rows), "succeeded": good,
        "success_rate": good / len(rows) if rows else None,
        "solved": sum(row["status"] in SOLVED for row in rows),
        "failed": sum(row["status"] not in SOLVED for row in rows),
        "statuses": dict(statuses.most_common()),
        "percentiles": {key: _percentiles([row[key] for row in rows]) for key in ("wall_time_s", "solver_time_s")},
        "worst_separation": {kind: _worst(rows, key) for kind, key in
                             (("straight", "min_separation_ratio"), ("poly", "min_separation_ratio_poly"))},
    }
    return SweepSummary(rows, totals, _by_parameter(rows), run)


def _percentiles(values: list[float | None]) -> dict[str, float]:
    found = [v for v in values if v is not None]
    if not found:
        return {}
    points = np.percentile(found, [50, 90, 99])
    return {"p50": float(points[0]), "p90": float(points[1]), "p99": float(points[2]), "max": float(max(found))}


def _worst(rows: list[dict[str, Any]], key: str) -> dict[str, Any] | None:
    found = [row for row in rows if row.get(key) is not None]
    if not found:
        return None
    row = min(found, key=lambda r: r[key])
    return {"ratio": row[key], "name": row["name"]}


def _by_parameter(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Success rate per value of every parameter that takes several values (seeds excepted)."""
    values: dict[str, dict[str, list[bool]]] = {}
    for row in rows:
        for key, value in row["parameters"].items():
            values.setdefault(key, {}).setdefault(json.dumps(value), []).append(row["succeeded"])
    table = {}
    for key, groups in values.items():
        if key == "seed" or len(groups) < 2:
            continue
        table[key] = [{"value": json.loads(value), "cases": len(flags), "succeeded": sum(flags),
                       "rate": sum(flags) / len(flags)} for value, flags in sorted(groups.items(), key=_order)]
    return table


def _order(item: tuple[str, list[bool]]) -> tuple[int, Any]:
    value = json.loads(item[0])
    return (0, value) if isinstance(value, (int, float)) and not isinstance(value, bool) else (1, item[0])
