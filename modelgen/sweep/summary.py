"""What the records of a sweep add up to: which cases succeeded, totals, success by parameter, the terminal table."""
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

    def to_json(self) -> dict[str, Any]:
        """The content of ``sweep.json``."""
        return {"cases": self.cases, "totals": self.totals, "by_parameter": self.by_parameter, "run": self.run}

    def table(self) -> str:
        """The summary as fixed-width text for the terminal."""
        t = self.totals
        lines = [f"cases {t['cases']}: {t['succeeded']} solved and separated ({percent(t['success_rate'])}), "
                 f"{t['failed']} failed",
                 "status: " + ", ".join(f"{status} {count}" for status, count in t["statuses"].items())]
        for label, key in (("time per case (s)", "wall_time_s"), ("solver time (s)", "solver_time_s")):
            p = t["percentiles"][key]
            if p:
                lines.append(f"{label:<18} " + "  ".join(f"{name} {value:.3f}" for name, value in p.items()))
        worst = t["worst_separation"]
        for kind in ("straight", "poly"):
            if worst[kind]:
                lines.append(f"worst separation ({kind}): {worst[kind]['ratio']:.4f} ({worst[kind]['name']})")
        for parameter, rows in self.by_parameter.items():
            lines.append(f"success by {parameter}:")
            lines += [f"  {str(row['value']):<16} {row['succeeded']:>5}/{row['cases']:<5} {percent(row['rate'])}"
                      for row in rows]
        failed = [c for c in self.cases if c["status"] not in SOLVED]
        if failed:
            lines.append("failed cases:")
            lines += [f"  {c['name']:<32} {c['status']:<10} {first_line(c.get('message'))}" for c in failed[:20]]
            if len(failed) > 20:
                lines.append(f"  ... and {len(failed) - 20} more (sweep.json)")
        lines.append(f"this run: {self.run['ran']} case(s) in {self.run['elapsed_s']:.1f} s on "
                     f"{self.run['workers']} worker(s)" + (f", {self.run['cases_per_s']:.2f} cases/s"
                                                           if self.run["cases_per_s"] else ""))
        return "\n".join(lines)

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


def percent(rate: float | None) -> str:
    """A rate as a percentage, for the terminal table and the report; ``–`` when there is none."""
    return "–" if rate is None else f"{100 * rate:.1f}%"


def first_line(text: str | None) -> str:
    """The first line of a message, at most 100 characters, for the lists of failed cases."""
    return (text or "").strip().splitlines()[0][:100] if (text or "").strip() else ""
