"""Write the classic problems of problems.py as .nl fixtures (text and binary) with modelgen's writer.

    python tests/solver_bin/make_fixtures.py            # into tests/solver_bin/fixtures/
    python tests/solver_bin/make_fixtures.py OUTDIR     # somewhere else (the tests do this into a tmp dir)

Each problem gives ``<name>.nl`` (text) and ``<name>_bin.nl`` (binary); the optima are in problems.py.
"""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import modelgen as mg  # noqa: E402
from problems import PROBLEMS  # noqa: E402


def write_all(outdir: Path) -> list[Path]:
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for p in PROBLEMS:
        model = p.build()
        for binary, stub in ((False, p.name), (True, p.name + "_bin")):
            nlmap = mg.write_nl(model, outdir / stub, binary=binary, names=False)
            written.append(Path(nlmap.nl_path))
    return written


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "fixtures"
    files = write_all(out)
    print(f"wrote {len(files)} .nl files into {out}")
