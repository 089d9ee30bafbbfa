"""``modelgen example [--out DIR]``: write the HS071 example as a commented .nl with names and list it."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..examples import hs071
from ..nl.listing import listing
from ..nl.reader import read_nl
from ..nl.writer import write_nl


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("example", help="write and show an example model", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("results/example"), help="output folder (default results/example)")
    parser.add_argument("--binary", action="store_true", help="write the binary .nl format instead of text")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    nlmap = write_nl(hs071.build(), args.out / "hs071", binary=args.binary, comments=not args.binary)
    nlmap.save(args.out / "hs071.map.json")
    print(f"wrote {nlmap.nl_path}, {nlmap.row_path}, {nlmap.col_path}", file=sys.stderr)
    sys.stdout.write(listing(read_nl(nlmap.nl_path)))
    return 0
