"""``bar diagram [FILE] --format mermaid|dot|svg|scxml [-o OUT]``: draw the statechart.

FILE is a robot file (its ``mode_manager.statechart`` is drawn) or a statechart file; the
default is the bar_lite robot. The file is validated like ``bar validate`` first, except
for the checks that open the model and policy files it names (a diagram needs none of them,
nor MuJoCo or onnxruntime to read them; ``bar validate`` runs those). Exit 0
when the diagram was written, 1 when the file is invalid (its problems are printed) or the
diagram cannot be made (e.g. ``svg`` without Graphviz), 2 when FILE cannot be read or OUT
cannot be written.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path

from bar.cli.validate import DEFAULT_CONFIG
from bar.modes.export import to_dot, to_mermaid, to_scxml, to_svg
from bar.modes.spec import Chart
from bar.validation import validate_path

FORMATS: dict[str, Callable[[Chart], str]] = {
    "mermaid": to_mermaid,
    "dot": to_dot,
    "svg": to_svg,
    "scxml": to_scxml,
}


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser(
        "diagram",
        help="draw the statechart (mermaid, dot, svg) or export it as SCXML",
        description="Draw the mode manager's statechart of a robot file or a statechart "
        "file. Safety-fault, fallback and error edges are drawn apart from operator "
        "intents; every state shows its controller and every guard is shown.",
    )
    p.add_argument("file", nargs="?", default=DEFAULT_CONFIG, metavar="FILE",
                   help=f"a robot file or a statechart file (default {DEFAULT_CONFIG})")
    p.add_argument("--format", choices=tuple(FORMATS), default="mermaid",
                   help="output format (default mermaid); svg needs Graphviz's dot")
    p.add_argument("-o", "--output", metavar="OUT", help="write here instead of stdout")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Validate FILE, then print or write its diagram."""
    path = Path(args.file)
    if not (path.is_file() and os.access(path, os.R_OK)):
        print(f"bar diagram: cannot read {args.file}: no such file or not readable",
              file=sys.stderr)
        return 2
    report = validate_path(path, open_files=False)
    if report.problems or report.chart is None:
        for problem in report.problems:
            print(problem, file=sys.stderr)
        n = len(report.problems)
        print(f"{args.file}: {n} problem{'s' if n != 1 else ''}; no diagram drawn",
              file=sys.stderr)
        return 1
    text = FORMATS[args.format](report.chart)  # GraphvizMissing → bar.cli.main prints it
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.output).write_text(text, encoding="utf-8")
    except OSError as exc:
        print(f"bar diagram: cannot write {args.output}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    return 0
