"""The ``bar`` command. No traceback reaches the user: errors are printed plainly."""

from __future__ import annotations

import argparse
import logging
import os
import sys

from bar.cli import can, demo, diagram, init, joy, mode, plot, policy, run, sim, validate
from bar.errors import BarError


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    from bar.cli import controllers, hardware_cmd, status, topic  # introspection (docs/ros2.md)

    parser = argparse.ArgumentParser(
        prog="bar", description="Statechart-driven controllers for MIT-mode humanoids."
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (validate, diagram, sim, plot, init, run, can, joy, demo, policy, mode,
                   status, controllers, hardware_cmd, topic):
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.run(args))
    except BarError as exc:
        print(f"bar {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"bar {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug in bar: say so without a traceback unless asked
        if os.environ.get("BAR_DEBUG"):
            raise
        print(
            f"bar {args.command}: internal error: {type(exc).__name__}: {exc} "
            "(set BAR_DEBUG=1 for a traceback)",
            file=sys.stderr,
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
