"""``bar validate [FILE ...]``: check robot files before anything moves.

Exit 0 when every file is valid, 1 when any problem was found (all of them printed), 2 for
usage errors or unreadable files (the readable ones are still checked and reported).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from bar.errors import Problem
from bar.validation import validate_path

DEFAULT_CONFIG = "configs/bar_lite.yaml"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("validate", help="check robot files (or ROS 2 controller files)")
    p.add_argument("files", nargs="*", default=[DEFAULT_CONFIG], metavar="FILE")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def unreadable_reason(file: str) -> str | None:
    """Why ``file`` cannot be read as a file, or None when it can."""
    path = Path(file)
    if not path.exists():
        return "no such file"
    if path.is_dir():
        return "is a directory, not a file"
    if not path.is_file():
        return "not a regular file"
    if not os.access(path, os.R_OK):
        return "permission denied"
    return None


def run(args: argparse.Namespace) -> int:
    """Check every readable file; print every problem; then every file that cannot be read."""
    unreadable = {f: why for f in args.files if (why := unreadable_reason(f)) is not None}
    for f, why in unreadable.items():
        print(f"bar validate: cannot read {f}: {why}", file=sys.stderr)
    problems: list[Problem] = []
    for f in args.files:
        if f in unreadable:
            continue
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
    if unreadable:
        return 2
    return 1 if problems else 0
