"""``bar init --from-mjcf MODEL.xml -o robot.yaml``: a starting robot file from any MJCF."""

from __future__ import annotations

import argparse
from pathlib import Path

from bar.config.from_mjcf import write_robot_files
from bar.errors import BarError, HardwareError
from bar.validation import validate_path


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("init", help="write a starting robot file for an MJCF model")
    p.add_argument("--from-mjcf", required=True, metavar="MODEL.xml")
    p.add_argument("-o", "--output", required=True, metavar="robot.yaml")
    p.add_argument("--name", help="robot name (default: the model file's stem)")
    p.add_argument("--base", choices=("auto", "fixed", "floating"), default="auto",
                   help="auto: floating if the model has a free joint, else fixed")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Write the files, then validate them as bar validate would."""
    try:
        robot, chart = write_robot_files(
            Path(args.from_mjcf), Path(args.output), args.name, args.base, args.force
        )
    except (FileExistsError, ValueError) as exc:
        raise BarError(str(exc)) from None
    except HardwareError:
        raise
    print(f"wrote {robot} and {chart}")
    report = validate_path(robot)
    for problem in report.problems:
        print(problem)
    if report.problems:
        print(f"{robot}: {len(report.problems)} problems (please report this as a bar bug)")
        return 1
    print(f"{robot}: OK — try: bar sim {robot}")
    return 0
