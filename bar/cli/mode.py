"""``bar mode INTENT``: send an operator intent to a running stack over Zenoh.

The same trigger services the gamepad's intents go through (``/bar/mode/<intent>``),
reached as Zenoh queryables of the stack's transport. The endpoint is the robot file's
``transport.listen`` (default ``configs/bar_lite.yaml``'s: ``tcp/127.0.0.1:7448``) or
``--connect``. The services' keys carry the robot's name (``bar/<robot>/srv/...``): the
robot file's ``robot.name`` (or its ``transport.namespace``), or ``--robot NAME``, so
the intent reaches that robot only; another stack on the same machine or Zenoh network
never answers it. The robot file's ``transport.auth`` credentials are presented. The
answer is printed as the stack gave it; exit 0 if the intent was carried out, 1 if it was
refused or nobody answered.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bar.cli.validate import DEFAULT_CONFIG
from bar.errors import BarError, ConfigError
from bar.modes.spec import Intent
from bar.topics import mode_trigger


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("mode", help="send DAMP, LOAD, START_* or QUIT to a running stack")
    p.add_argument("intent", type=str.lower, choices=[i.value for i in Intent])
    p.add_argument("--config", default=DEFAULT_CONFIG,
                   help="robot file whose transport section says where the stack listens")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="the stack's Zenoh endpoint (default: the config's transport.listen)")
    p.add_argument("--robot", metavar="NAME",
                   help="the robot to reach (default: the robot file's robot.name)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the answer (default 5)")
    p.set_defaults(run=run)


def transport_of(path: str):  # type: ignore[no-untyped-def]
    """The ``transport:`` section of a robot file, read on its own (defaults if absent)."""
    from pydantic import ValidationError

    from bar.files.pydantic_errors import validation_problems
    from bar.files.yaml_source import load_yaml
    from bar.transport.spec import TransportSpec, namespace_of

    data, positions = load_yaml(Path(path))
    section = data.get("transport", {}) if isinstance(data, dict) else {}
    try:
        spec = TransportSpec.model_validate(section or {})
    except ValidationError as exc:
        raise ConfigError(validation_problems(exc, section, positions, ("transport",),
                                              TransportSpec)) from None
    robot = data.get("robot") if isinstance(data, dict) else None
    name = robot.get("name") if isinstance(robot, dict) else None
    if spec.namespace is None and isinstance(name, str) and name:
        spec = spec.model_copy(update={"namespace": namespace_of(name)})
    return spec


def run(args: argparse.Namespace) -> int:
    """Connect, call, print the answer."""
    from bar.transport import Bus
    from bar.transport.spec import TransportSpec, namespace_of
    from bar.transport.zenoh_bridge import TransportError, ZenohBridge

    if args.connect and not Path(args.config).is_file():
        spec = TransportSpec()
    else:
        spec = transport_of(args.config)
    if args.robot is not None:
        if not args.robot:
            raise BarError("--robot needs a robot name")
        spec = spec.model_copy(update={"namespace": namespace_of(args.robot)})
    endpoints = list(args.connect) if args.connect else spec.peer_endpoints()
    prefix = spec.key_space()
    robot = f"robot {spec.namespace}" if spec.namespace else "a stack"
    bridge = ZenohBridge(Bus(), connect=endpoints, mode="client", key_prefix=prefix,
                         auth=spec.auth)
    try:
        bridge.open()
    except TransportError as exc:
        if "transport:" in str(exc):  # a credentials file that is missing or empty
            raise BarError(str(exc)) from None
        raise BarError(f"no running stack at {', '.join(endpoints)} (start bar sim or bar run "
                       "with this robot file, or give --connect ENDPOINT)") from None
    try:
        reply = bridge.call(mode_trigger(args.intent), timeout=args.timeout)
    finally:
        bridge.close()
    if reply is None:
        raise BarError(f"{robot} at {', '.join(endpoints)} did not answer "
                       f"{mode_trigger(args.intent)} within {args.timeout:g} s (is that "
                       f"robot's stack running there? keys: {prefix}/srv/...)")
    print(reply.message)
    return 0 if reply.success else 1
