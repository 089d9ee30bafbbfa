"""The report of a sweep: the terminal table, ``sweep.json`` and the self-contained ``report.html`` with its figures.

It renders a summary as data (``modelgen.sweep.SweepSummary`` has the fields of :class:`SweepData`).
"""
from __future__ import annotations

import base64
import io
import json
import math
from pathlib import Path
from typing import Any, Protocol

from modelgen.templating import render_template

SUMMARY, REPORT = "sweep.json", "report.html"


class SweepData(Protocol):
    """What a sweep's summary holds: every case's record, totals, success by parameter, this run's
    throughput, the cases not solved, and the polynomial separation ratio that counts as separated."""

    cases: list[dict[str, Any]]
    totals: dict[str, Any]
    by_parameter: dict[str, list[dict[str, Any]]]
    run: dict[str, Any]
    files: dict[str, str]
    poly_threshold: float

    @property
    def failed_cases(self) -> list[dict[str, Any]]: ...

    def to_json(self) -> dict[str, Any]: ...


def write_summary(summary: SweepData, out: Path) -> None:
    """``sweep.json`` and the self-contained ``report.html`` (figures as embedded PNG)."""
    paths = {"summary": out / SUMMARY, "report": out / REPORT}
    paths["summary"].write_text(json.dumps(summary.to_json(), indent=2) + "\n")
    failed = [c | {"first_line": first_line(c.get("message"))} for c in summary.failed_cases]
    paths["report"].write_text(render_template("sweep_report.html.j2", summary=summary, table=summary_table(summary),
                                               figures=figures(summary), failed=failed,
                                               number=_number, percent=percent))
    summary.files = {key: str(path) for key, path in paths.items()}


def summary_table(summary: SweepData) -> str:
    """The summary as fixed-width text for the terminal."""
    t = summary.totals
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
    for parameter, rows in summary.by_parameter.items():
        lines.append(f"success by {parameter}:")
        lines += [f"  {str(row['value']):<16} {row['succeeded']:>5}/{row['cases']:<5} {percent(row['rate'])}"
                  for row in rows]
    failed = summary.failed_cases
    if failed:
        lines.append("failed cases:")
        lines += [f"  {c['name']:<32} {c['status']:<10} {first_line(c.get('message'))}" for c in failed[:20]]
        if len(failed) > 20:
            lines.append(f"  ... and {len(failed) - 20} more (sweep.json)")
    lines.append(f"this run: {summary.run['ran']} case(s) in {summary.run['elapsed_s']:.1f} s on "
                 f"{summary.run['workers']} worker(s)" + (f", {summary.run['cases_per_s']:.2f} cases/s"
                                                          if summary.run["cases_per_s"] else ""))
    return "\n".join(lines)


def percent(rate: float | None) -> str:
    """A rate as a percentage, for the terminal table and the report; ``–`` when there is none."""
    return "–" if rate is None else f"{100 * rate:.1f}%"


def first_line(text: str | None) -> str:
    """The first line of a message, at most 100 characters, for the lists of failed cases."""
    return (text or "").strip().splitlines()[0][:100] if (text or "").strip() else ""


def figures(summary: SweepData) -> list[dict[str, str]]:
    """Histogram of case times, polynomial separation against time, success rate per parameter (base64 PNG)."""
    from matplotlib.figure import Figure

    rows = summary.cases
    timed = [row for row in rows if row.get("wall_time_s") is not None]
    found = []
    if timed:
        fig = Figure(figsize=(6, 3.5))
        ax = fig.add_subplot()
        ax.hist([row["wall_time_s"] for row in timed], bins=min(40, max(5, len(timed) // 5)), color="#4477aa")
        ax.set(xlabel="time per case (s)", ylabel="cases", title="Case times")
        found.append({"title": "Case times", "data": _png(fig)})
        separated = [row for row in timed if row.get("min_separation_ratio_poly") is not None]
        fig = Figure(figsize=(6, 3.5))
        ax = fig.add_subplot()
        for ok, colour, label in ((True, "#228833", "solved and separated"), (False, "#ee6677", "other")):
            chosen = [row for row in separated if row["succeeded"] == ok]
            ax.scatter([row["wall_time_s"] for row in chosen], [row["min_separation_ratio_poly"] for row in chosen],
                       s=12, color=colour, label=label)
        ax.axhline(summary.poly_threshold, color="grey", linestyle="--", linewidth=0.8)
        ax.set(xlabel="time per case (s)", ylabel="polynomial separation ratio", title="Separation against time")
        ax.legend(loc="best", fontsize="small")
        found.append({"title": "Polynomial separation against time", "data": _png(fig)})
    if summary.by_parameter:
        count = len(summary.by_parameter)
        fig = Figure(figsize=(6, 2.6 * count))
        for index, (parameter, table) in enumerate(summary.by_parameter.items(), start=1):
            ax = fig.add_subplot(count, 1, index)
            ax.bar([str(row["value"]) for row in table], [100 * row["rate"] for row in table], color="#66ccee")
            ax.set(ylabel="success (%)", ylim=(0, 105), title=f"Success by {parameter}")
        fig.tight_layout()
        found.append({"title": "Success rate per parameter", "data": _png(fig)})
    return found


def _png(fig: Any) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100, bbox_inches="tight")
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _number(value: Any, digits: int = 3) -> str:
    """A table cell: ``–`` for nothing, fixed digits for a real."""
    if value is None:
        return "–"
    if isinstance(value, float):
        return "–" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)
