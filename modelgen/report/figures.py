"""The figures of one solved scenario, as the writer that :class:`~modelgen.trajectory.SolveOptions` takes."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modelgen.report import animation, plots
from modelgen.trajectory.scenario import Scenario
from modelgen.trajectory.solution import Trajectory


@dataclass(frozen=True)
class ScenarioFigures:
    """The PNG figures (:mod:`plots`), the animated view ``animation.html`` and, with ``gif``, ``animation.gif``.

    Pass one as ``SolveOptions(figures=ScenarioFigures())``; the pipeline calls it with the answer
    and its separation check once the checks have run.
    """

    gif: bool = False

    def __call__(self, scenario: Scenario, trajs: list[Trajectory], separation: dict[str, Any] | None,
                 folder: Path) -> dict[str, str]:
        figures = plots.write_figures(scenario, trajs, folder, separation["pairs"] if separation else None)
        figures["animation"] = str(animation.write_animation(scenario, trajs, folder, separation))
        if self.gif:
            figures["gif"] = str(animation.write_gif(scenario, trajs, folder))
        return figures
