"""``bar controllers list | switch``: ros2 control's list_controllers and switch_controllers.

``list`` prints each controller's name, type, state, update rate and interfaces (claimed,
required command, required state — ``ros2 control list_controllers``'s columns) and its
fallbacks. ``switch`` asks the stack to activate and deactivate controllers; the stack
refuses unless its robot file sets ``mode_manager.manual_switching: true``, and mode
controllers switch only through the chart (docs/ros2.md#bar-controllers-switch).
Exit 0 when done, 1 when refused.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from bar.cli.stack_args import add_stack_options, client_for
from bar.errors import BarError


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("controllers", help="list or switch the controllers of a running stack")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    ls = verbs.add_parser("list", help="every controller: type, state, rate, interfaces")
    add_stack_options(ls)
    ls.add_argument("--format", choices=("text", "json"), default="text")
    ls.add_argument("--interfaces", action="store_true",
                    help="list each controller's interfaces, not just their counts")
    ls.set_defaults(run=run_list)
    sw = verbs.add_parser("switch", help="activate/deactivate controllers (if allowed)")
    add_stack_options(sw)
    sw.add_argument("--activate", nargs="+", default=[], metavar="NAME")
    sw.add_argument("--deactivate", nargs="+", default=[], metavar="NAME")
    sw.add_argument("--strict", action="store_true",
                    help="fail the whole request on any problem (default: best effort)")
    sw.set_defaults(run=run_switch)


def format_controllers(rows: list[dict[str, Any]], interfaces: bool = False) -> str:
    """The text table."""
    head = ("name", "type", "state", "rate Hz", "claimed", "req. command", "req. state",
            "fallbacks")
    table = [head] + [(
        r["name"], r["type"], r["state"], f"{r['update_rate']:g}",
        str(len(r["claimed_interfaces"])), str(len(r["required_command_interfaces"])),
        str(len(r["required_state_interfaces"])), ", ".join(r["fallback_controllers"]) or "-",
    ) for r in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
             for row in table]
    if interfaces:
        for r in rows:
            lines.append(f"{r['name']}:")
            for key, label in (("claimed_interfaces", "claimed"),
                               ("required_command_interfaces", "required command"),
                               ("required_state_interfaces", "required state")):
                lines.append(f"  {label}: {' '.join(r[key]) or '-'}")
    return "\n".join(lines)


def run_list(args: argparse.Namespace) -> int:
    """Ask and print."""
    with client_for(args) as client:
        answer = client.ask("controllers")
    if not answer["ok"]:
        raise BarError(answer["message"])
    print(json.dumps(answer["data"], indent=2) if args.format == "json"
          else format_controllers(answer["data"], args.interfaces))
    return 0


def run_switch(args: argparse.Namespace) -> int:
    """Ask the stack to switch; print its answer."""
    if not args.activate and not args.deactivate:
        raise BarError("nothing to switch: give --activate NAME and/or --deactivate NAME")
    with client_for(args) as client:
        answer = client.ask("switch", {"activate": args.activate,
                                       "deactivate": args.deactivate, "strict": args.strict})
    print(answer["message"])
    return 0 if answer["ok"] else 1
