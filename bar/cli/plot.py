"""``bar plot FILE.mcap -o FILE.png``: joint positions against references, modes as bands."""

from __future__ import annotations

import argparse

from bar.record import plot_recording


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("plot", help="plot a recording made with bar sim --record")
    p.add_argument("recording", metavar="FILE.mcap")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png")
    p.add_argument("--joints", help="comma-separated joints (default: those that move most)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Draw the plot."""
    joints = [j.strip() for j in args.joints.split(",")] if args.joints else None
    out = plot_recording(args.recording, args.output, joints)
    print(f"plot: {out}")
    return 0
