"""The plots stage of ``modelgen solve`` on crossing traffic: the PNG figures and ``animation.html``.

    python benchmarks/plots.py [--vehicles 100] [--seed 0] [--repeat 3] [--smoke]

Each of ``--repeat`` rounds runs in a fresh process, as ``modelgen solve`` does: it solves
``crossing(N, seed)`` without plots, then times what the plots stage does, part by part
(``trajectories.png``, which includes matplotlib's import, ``relative_motion.png``,
``animation.html``), wall seconds and the plots' CPU seconds (which a busy machine inflates
less), and counts the warnings they raise. The peer is the same case's solves (the solver
processes of all rounds), measured in the same process. The last line is the median round's
``plots / solves: <number>x (plots <seconds> s, <seconds> s of CPU, solves <seconds> s, <n> warnings)``. ``--smoke`` is
a crossing of 10, one round.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from modelgen.scenarios.generators import build
from modelgen.trajectory import SolveOptions, solve_scenario

SMOKE = {"vehicles": 10, "repeat": 1}


def parse_arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--vehicles", type=int, default=100, help="vehicles of the crossing traffic")
    parser.add_argument("--seed", type=int, default=0, help="seed of the crossing traffic")
    parser.add_argument("--repeat", type=int, default=3, help="rounds, each in a fresh process; the median is reported")
    parser.add_argument("--smoke", action="store_true", help="a crossing of 10, one round")
    parser.add_argument("--round", type=Path, help=argparse.SUPPRESS)  # one timed round in this process
    known, _ = parser.parse_known_args()
    if known.smoke:
        parser.set_defaults(**SMOKE)
    return parser.parse_args()


def timed_round(args: argparse.Namespace, folder: Path) -> dict[str, float]:
    """Solve (no plots), then the plots stage's parts one by one: their seconds, the solves', and warnings."""
    from modelgen.report import animation, plots  # neither imports matplotlib before its first figure

    result = solve_scenario(build("crossing", n=args.vehicles, seed=args.seed), SolveOptions())
    sc, trajs, sep = result.scenario, result.trajectories, result.checks["separation"]
    parts = {"trajectories": lambda: plots.plot_trajectories(sc, trajs, folder / "trajectories.png", sep["pairs"]),
             "relative_motion": lambda: plots.plot_relative_motion(sc, trajs, folder / "relative_motion.png", sep["pairs"]),
             "animation": lambda: animation.write_animation(sc, trajs, folder, sep)}
    seconds: dict[str, float] = {"solves": result.times["solve"]}
    cpu = time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name, work in parts.items():
            start = time.perf_counter()
            work()
            seconds[name] = time.perf_counter() - start
    seconds["plots_cpu"] = time.process_time() - cpu
    seconds["warnings"] = len(caught)
    return seconds


def main() -> None:
    args = parse_arguments()
    with tempfile.TemporaryDirectory(prefix="modelgen-plots-") as folder:
        if args.round:
            print(json.dumps(timed_round(args, Path(folder))))
            return
        rounds = []
        for _ in range(args.repeat):
            run = subprocess.run([sys.executable, __file__, "--vehicles", str(args.vehicles), "--seed", str(args.seed),
                                  "--round", folder], capture_output=True, text=True, check=True)
            rounds.append(json.loads(run.stdout.strip().splitlines()[-1]))
    names = ("trajectories", "relative_motion", "animation")
    for entry in rounds:
        entry["plots"] = sum(entry[name] for name in names)
    print(f"crossing traffic of {args.vehicles} (seed {args.seed}): seconds per part of the plots stage")
    columns = (*names, "plots", "plots_cpu", "solves")
    print(f"{'round':<6}" + "".join(f"{name:>16}" for name in columns) + f"{'warnings':>10}")
    for index, entry in enumerate(rounds):
        print(f"{index + 1:<6}" + "".join(f"{entry[name]:>16.3f}" for name in columns) + f"{entry['warnings']:>10d}")
    median = sorted(rounds, key=lambda entry: entry["plots"])[len(rounds) // 2]
    print(f"plots / solves: {median['plots'] / median['solves']:.2f}x (plots {median['plots']:.2f} s, "
          f"{median['plots_cpu']:.2f} s of CPU, solves {median['solves']:.2f} s, {median['warnings']} warnings)")

if __name__ == "__main__":
    main()
