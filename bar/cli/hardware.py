"""``bar hardware interfaces``: ros2 control's list_hardware_interfaces for a running stack."""

from __future__ import annotations

import argparse
import json
from typing import Any

from bar.cli.stack_args import add_stack_options, client_for
from bar.errors import BarError


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("hardware", help="the hardware interfaces of a running stack")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    hi = verbs.add_parser("interfaces", help="command and state interfaces, and who claims them")
    add_stack_options(hi)
    hi.add_argument("--format", choices=("text", "json"), default="text")
    hi.set_defaults(run=run)


def format_interfaces(data: dict[str, Any]) -> str:
    """As ``ros2 control list_hardware_interfaces`` prints them."""
    lines = [f"hardware: {data['hardware']}", "command interfaces"]
    for i in data["command_interfaces"]:
        claimed = f" [claimed by {i['claimed_by']}]" if i["claimed"] else " [unclaimed]"
        lines.append(f"\t{i['name']} [{'available' if i['available'] else 'unavailable'}]"
                     f"{claimed}")
    lines.append("state interfaces")
    lines += [f"\t{i['name']}" for i in data["state_interfaces"]]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Ask and print."""
    with client_for(args) as client:
        answer = client.ask("hardware_interfaces")
    if not answer["ok"]:
        raise BarError(answer["message"])
    print(json.dumps(answer["data"], indent=2) if args.format == "json"
          else format_interfaces(answer["data"]))
    return 0
