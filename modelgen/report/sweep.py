"""The report of a sweep: ``sweep.json`` and the self-contained ``report.html`` with its figures."""
from __future__ import annotations

import base64
import io
import json
import math
from pathlib import Path
from typing import Any

from modelgen.sweep.summary import POLY_THRESHOLD, SOLVED, SweepSummary, first_line, percent
from modelgen.templating import render_template

SUMMARY, REPORT = "sweep.json", "report.html"


def write_summary(summary: SweepSummary, out: Path) -> None:
    """``sweep.json`` and the self-contained ``report.html`` (figures as embedded PNG)."""
    paths = {"summary": out / SUMMARY, "report": out / REPORT}
    paths["summary"].write_text(json.dumps(summary.to_json(), indent=2) + "\n")
    failed = [c | {"first_line": first_line(c.get("message"))} for c in summary.cases if c["status"] not in SOLVED]
    paths["report"].write_text(render_template("sweep_report.html.j2", summary=summary, table=summary.table(),
                                               figures=figures(summary), failed=failed,
                                               number=_number, percent=percent))
    summary.files = {key: str(path) for key, path in paths.items()}


def figures(summary: SweepSummary) -> list[dict[str, str]]:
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
        ax.axhline(POLY_THRESHOLD, color="grey", linestyle="--", linewidth=0.8)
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
