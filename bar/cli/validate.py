"""``bar validate [FILE ...]``: check robot files before anything moves.

Exit 0 when every file is valid, 1 when any problem was found (all of them printed), 2 for
usage errors or unreadable files.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from bar.validation import validate_path
from bar.errors import Problem

DEFAULT_CONFIG = "configs/bar_lite.yaml"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("validate", help="check robot files (or ROS 2 controller files)")
    p.add_argument("files", nargs="*", default=[DEFAULT_CONFIG], metavar="FILE")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Check every file; print every problem."""
    unreadable = [f for f in args.files if not (Path(f).is_file() and os.access(f, os.R_OK))]
    if unreadable:
        for f in unreadable:
            print(f"bar validate: cannot read {f}: no such file or not readable", file=sys.stderr)
        return 2
    problems: list[Problem] = []
    for f in args.files:
        found = validate_path(f).problems
        problems += found
        if args.format == "text":
            for p in found:
                print(p)
            if found:
                print(f"{f}: {len(found)} problem{'s' if len(found) != 1 else ''}")
            else:
                print(f"{f}: OK")
    if args.format == "json":
        print(json.dumps([p.as_dict() for p in problems], indent=2))
    return 1 if problems else 0
