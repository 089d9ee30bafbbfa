"""Table I of the paper beside our measurements: rows, machine facts, and the Jinja2-rendered report."""
from __future__ import annotations

import base64
import json
import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..templating import render_template


@dataclass(frozen=True)
class PaperCase:
    """One case of the paper: the bundled scenario, its reported solve time and finishing times."""

    scenario: str
    label: str
    paper_time_s: float | None
    paper_finishing_times: dict[str, float]


CASES: tuple[PaperCase, ...] = (
    PaperCase("table1_case1", "1: 2 vehicles (Fig. 4a)", 1.015, {"a1": 19.0, "a2": 11.0}),
    PaperCase("table1_case2", "2: 3 vehicles (Fig. 4c)", 5.564, {"a1": 19.0, "a2": 15.0, "a3": 20.0}),
    PaperCase("table1_case3", "3: 4 vehicles (Fig. 4e)", 20.157, {"a1": 29.0, "a2": 15.0, "a3": 20.0}),
    PaperCase("fig3_obstacles", "Fig. 3: one aircraft, two 4-D obstacles", None, {}),
)
PAPER_MACHINE = "AMPL + IPOPT on a 3.4 GHz quad-core desktop PC with 3 GB of RAM (about 2013)"


DEFAULT_FIELDS = ("status", "rounds", "refinement_passes", "refinement_note", "pairs_in_nlp", "pairs_certified",
                  "pairs_uncertified", "iterations", "solver_time_s", "pipeline_time_s", "objective", "finishing_times",
                  "min_separation_ratio", "min_separation_ratio_poly", "solver_options", "files")


def case_entry(case: PaperCase, paper: dict[str, Any], default: dict[str, Any] | None = None) -> dict[str, Any]:
    """The paper's setting's results, with the paper's figures and the speed-up over them, and the
    default setting's (rounds, certificates, refinement) under ``default`` with its extra pipeline time."""
    solver_time = paper.get("solver_time_s")
    speedup = case.paper_time_s / solver_time if case.paper_time_s and solver_time else None
    entry = {**paper, "label": case.label, "paper_time_s": case.paper_time_s,
             "paper_finishing_times": case.paper_finishing_times, "speedup": speedup}
    if default is not None:
        entry["default"] = {key: default.get(key) for key in DEFAULT_FIELDS}
        both = (default.get("pipeline_time_s"), paper.get("pipeline_time_s"))
        entry["default"]["extra_time_s"] = both[0] - both[1] if None not in both else None
    return entry


def machine() -> dict[str, Any]:
    """What this run was measured on (the paper's hardware differs: ratios are indicative)."""
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu or platform.processor(), "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "platform": platform.platform()}


def solver_version(solver: str) -> str:
    """The first line the solver prints for ``-v``."""
    try:
        out = subprocess.run([solver, "-v"], capture_output=True, text=True, timeout=10)
        return (out.stdout or out.stderr).strip().splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError):
        return "unknown"


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _signed(value: float | None) -> str:
    return "–" if value is None else f"{value:+.3f}"


# what the default setting's "extra" column is, beside each table that has it
EXTRA_MEANING = ("the default setting's pipeline time minus the paper setting's; negative where it is faster, "
                 "as its NLPs hold only the interval pairs that need avoidance")


def _times(values: dict[str, float] | None) -> str:
    if not values:
        return "–"
    return ", ".join(f"{k} {v:.1f}" for k, v in values.items())


def linear_solver(solver_options: dict[str, Any] | None) -> str:
    """The linear solver the options in effect name (``linear_solver``), else the solver's own default."""
    return str((solver_options or {}).get("linear_solver") or "solver's default")


def default_rows(cases: list[dict[str, Any]]) -> list[dict[str, str]]:
    """Formatted cells of the default setting's table, one row per case that ran it."""
    rows = []
    for c in cases:
        d = c.get("default")
        if d is None:
            continue
        rows.append({
            "case": c["label"], "status": d["status"], "rounds": str(len(d["rounds"] or [])),
            "passes": _fmt(d["refinement_passes"]), "in_nlp": _fmt(d["pairs_in_nlp"]),
            "certified": _fmt(d["pairs_certified"]), "uncertified": _fmt(d["pairs_uncertified"]),
            "solver": _fmt(d["solver_time_s"]), "pipeline": _fmt(d["pipeline_time_s"]),
            "extra": _signed(d["extra_time_s"]), "objective": _fmt(d["objective"], 2),
            "separation": _fmt(d["min_separation_ratio"]),
            "separation_poly": _fmt(d["min_separation_ratio_poly"]), "finishing": _times(d["finishing_times"]),
            "note": d["refinement_note"] or "", "linear_solver": linear_solver(d["solver_options"]),
        })
    return rows


def table_rows(cases: list[dict[str, Any]]) -> list[dict[str, str]]:
    """Formatted cells of the table, one row per case."""
    return [{
        "case": c["label"],
        "status": c["status"],
        "paper": _fmt(c["paper_time_s"]),
        "solver": _fmt(c["solver_time_s"]),
        "pipeline": _fmt(c["pipeline_time_s"]),
        "speedup": "–" if c["speedup"] is None else f"{c['speedup']:.0f}x",
        "iterations": _fmt(c["iterations"]),
        "objective": _fmt(c["objective"], 2),
        "finishing": _times(c["finishing_times"]),
        "paper_finishing": _times(c["paper_finishing_times"]),
        "separation": _fmt(c["min_separation_ratio"]),
        "separation_poly": _fmt(c["min_separation_ratio_poly"]),
        "incursion": f"{c['max_obstacle_incursion']:.1e}" if c.get("max_obstacle_incursion") is not None else "–",
        "reintegration": f"{c['reintegration_error']:.1e}" if c.get("reintegration_error") is not None else "–",
        "linear_solver": linear_solver(c.get("solver_options")),
    } for c in cases]


def _figures(case: dict[str, Any], out: Path) -> list[dict[str, str]]:
    """The case's PNG figures, embedded; ``wide`` ones (the relative-motion grid) get the full width."""
    figures = []
    for key, path in case["files"].items():
        if str(path).endswith(".png") and Path(path).exists():
            data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
            figures.append({"name": key, "path": os.path.relpath(path, out), "data": data,
                            "wide": key == "relative_motion"})
    return figures


def _animations(case: dict[str, Any], out: Path) -> list[dict[str, str]]:
    """Links to the case's ``animation.html`` pages that exist: the paper setting's in ``<case>/``,
    the default setting's in ``<case>/default/``."""
    folder = Path(case["scenario"])
    candidates = (("paper setting", folder / "animation.html"), ("default setting", folder / "default" / "animation.html"))
    return [{"setting": setting, "path": path.as_posix()} for setting, path in candidates if (out / path).exists()]


def write_report(summary: dict[str, Any], out: Path) -> dict[str, Path]:
    """``report.md``, the self-contained ``report.html`` and ``results.json`` in ``out``."""
    rows = table_rows(summary["cases"])
    context = {"summary": summary, "rows": rows, "defaults": default_rows(summary["cases"]), "paper_machine": PAPER_MACHINE,
               "extra_meaning": EXTRA_MEANING,
               "figures": {c["scenario"]: _figures(c, out) for c in summary["cases"]},
               "animations": {c["scenario"]: _animations(c, out) for c in summary["cases"]}}
    paths = {"markdown": out / "report.md", "html": out / "report.html", "results": out / "results.json"}
    paths["markdown"].write_text(render_template("table1_report.md.j2", **context))
    paths["html"].write_text(render_template("table1_report.html.j2", **context))
    paths["results"].write_text(json.dumps(summary, indent=2) + "\n")
    return paths


def terminal_table(summary: dict[str, Any]) -> str:
    """The table as fixed-width text for the terminal."""
    rows, defaults = table_rows(summary["cases"]), default_rows(summary["cases"])
    width = max([len("case"), *(len(r["case"]) for r in rows + defaults)])
    return render_template("table1_terminal.txt.j2", rows=rows, defaults=defaults, summary=summary, width=width,
                           extra_meaning=EXTRA_MEANING)
