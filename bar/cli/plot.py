"""``bar plot FILE.mcap -o FILE.png``: joint positions against references, modes as bands."""

from __future__ import annotations

import argparse

from bar.record import plot_recording
from bar.record.plot import plot_piano_roll


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("plot", help="plot a recording made with bar sim --record")
    p.add_argument("recording", metavar="FILE.mcap")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png")
    p.add_argument("--joints", help="comma-separated joints (default: those that move most)")
    p.add_argument("--piano", action="store_true",
                   help="draw a piano roll: the song's goal against the keys played")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Draw the plot."""
    if args.piano:
        print(f"plot: {plot_piano_roll(args.recording, args.output)}")
        return 0
    joints = [j.strip() for j in args.joints.split(",")] if args.joints else None
    out = plot_recording(args.recording, args.output, joints)
    print(f"plot: {out}")
    return 0
