"""``bar status``: the running stack's mode, active controller, rates, faults and uptime."""

from __future__ import annotations

import argparse
import json
from typing import Any

from bar.cli.stack_args import add_stack_options, client_for
from bar.errors import BarError


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("status", help="mode, controllers, rates and faults of a running stack")
    add_stack_options(p)
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def format_status(s: dict[str, Any]) -> str:
    """The text form."""
    rates = s["rates"]
    lines = [
        f"robot:       {s['robot']}",
        f"mode:        {s['mode']} for {s['time_in_mode_s']:.3f} s "
        f"(controller {s['controller'] or 'none'})",
        f"active:      {', '.join(s['active_controllers']) or 'none'}",
        f"rates:       loop {rates['update_rate_hz']:g} Hz configured, "
        f"{rates['measured_hz']:.1f} ticks/s measured, real-time factor "
        f"{rates['real_time_factor']:.2f}; mode manager {rates['mode_manager_hz']:g} Hz",
        f"safety:      {'ok' if s['safety_ok'] else 'FAULT: ' + s['safety_message']}"
        f" ({s['fault_count']} fault(s) since start)",
    ]
    lines += [f"  fault:     {f}" for f in s["faults"]]
    if s["fallbacks"]:
        lines.append(f"fallbacks:   {s['fallbacks']}")
    if s["mode_manager_failure"]:
        lines.append(f"mode manager failed: {s['mode_manager_failure']}")
    if s["last_refusal"]:
        lines.append(f"last refusal: {s['last_refusal']['intent']}: "
                     f"{s['last_refusal']['reason']}")
    lines.append(f"uptime:      {s['uptime_s']:.1f} s (stack clock {s['stack_time_s']:.3f} s, "
                 f"{s['ticks']} ticks)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Ask and print."""
    with client_for(args) as client:
        answer = client.ask("status")
    if not answer["ok"]:
        raise BarError(answer["message"])
    print(json.dumps(answer["data"], indent=2) if args.format == "json"
          else format_status(answer["data"]))
    return 0
