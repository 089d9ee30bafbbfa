"""``modelgen show FILE.nl``: print any .nl file as readable algebra with header statistics."""
from __future__ import annotations

import argparse
import sys

from ..errors import NLFormatError
from ..nl.listing import listing
from ..nl.reader import read_nl


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("show", help="print an .nl file as algebra", description=__doc__)
    parser.add_argument("file", help="the .nl file (text or binary); .row/.col beside it supply names")
    parser.add_argument("--limit", type=int, default=None, help="show at most this many entries per section")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    try:
        problem = read_nl(args.file)
    except NLFormatError as error:
        raise NLFormatError(error.path, error.where, escaped(error.problem)) from None
    sys.stdout.write(listing(problem, args.limit))
    return 0


def escaped(text: str) -> str:
    """Text with what is not printable ASCII written as escapes (``\\xff``): a damaged file's bytes,
    quoted in the reader's message, would otherwise reach the terminal as they are."""
    return "".join(c if " " <= c <= "~" else c.encode("unicode_escape").decode("ascii") for c in text)
