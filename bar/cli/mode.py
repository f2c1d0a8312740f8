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

``bar mode cmd_vel VX VY WZ`` requests a base velocity instead: it puts a Twist on the
stack's ``/cmd_vel`` over the same session and prints the command the stack then
publishes on ``/velocity_command`` (clamped to its ranges); exit 1 if none matching came
within the timeout (the stack is not subscribed to /cmd_vel, or a fault holds it at zero).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bar.cli.validate import DEFAULT_CONFIG
from bar.errors import BarError, ConfigError
from bar.modes.spec import Intent
from bar.policy.command import CMD_VEL_TOPIC, VELOCITY_COMMAND_TOPIC
from bar.topics import mode_trigger
from bar.transport import Bus

CMD_VEL = "cmd_vel"
RESEND_S = 0.2


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("mode", help="send DAMP, LOAD, START_* or QUIT to a running stack")
    p.add_argument("intent", type=str.lower, choices=[i.value for i in Intent] + [CMD_VEL])
    p.add_argument("velocity", nargs="*", type=float, metavar="V",
                   help="with cmd_vel: VX VY WZ (m/s, m/s, rad/s)")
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
    velocity = _velocity(args)
    bus = Bus()
    cmd = velocity is not None
    bridge = ZenohBridge(bus, connect=endpoints, mode="client", key_prefix=prefix,
                         auth=spec.auth, publish=[CMD_VEL_TOPIC] if cmd else [],
                         subscribe=[VELOCITY_COMMAND_TOPIC] if cmd else [])
    try:
        bridge.open()
    except TransportError as exc:
        if "transport:" in str(exc):  # a credentials file that is missing or empty
            raise BarError(str(exc)) from None
        raise BarError(f"no running stack at {', '.join(endpoints)} (start bar sim or bar run "
                       "with this robot file, or give --connect ENDPOINT)") from None
    if velocity is not None:
        try:
            return _request_velocity(bus, velocity, args.timeout, robot, endpoints)
        finally:
            bridge.close()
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


def _velocity(args: argparse.Namespace) -> tuple[float, float, float] | None:
    """The cmd_vel request (None for an intent); BarError when the numbers are wrong."""
    import math

    values = list(args.velocity)
    if args.intent != CMD_VEL:
        if values:
            raise BarError(f"{args.intent} takes no numbers (only cmd_vel VX VY WZ does)")
        return None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise BarError("cmd_vel needs three numbers: bar mode cmd_vel VX VY WZ (m/s, m/s, "
                       "rad/s), e.g. bar mode cmd_vel 0.5 0 0")
    return values[0], values[1], values[2]


def _taken(request: tuple[float, float, float], command: tuple[float, float, float]) -> bool:
    """Whether ``command`` is ``request`` as the stack clamps it (each value toward 0).

    A value clamped to exactly 0 cannot be told from the command before the request, so
    it does not count (the wait then ends with the command the stack publishes).
    """
    for want, got in zip(request, command, strict=True):
        if abs(want - got) <= 1e-9:
            continue
        if not (abs(got) < abs(want) and got * want > 0):
            return False
    return True


def _request_velocity(bus: Bus, velocity: tuple[float, float, float], timeout: float,
                      robot: str, endpoints: list[str]) -> int:
    """Put the request on /cmd_vel until the stack's /velocity_command shows it taken."""
    import time

    from bar.policy.command import request_values, twist
    from bar.transport import RealtimeBuffer, reliable

    seen: RealtimeBuffer[object] = RealtimeBuffer()
    sub = bus.subscribe(VELOCITY_COMMAND_TOPIC, seen.write, reliable(1))
    pub = bus.publisher(CMD_VEL_TOPIC)
    deadline = time.monotonic() + timeout
    last_put = -1.0
    command = None
    try:
        while time.monotonic() < deadline:
            now = time.monotonic()
            if now - last_put >= RESEND_S:  # a put before the subscription reached the
                pub.publish(twist(*velocity))  # stack is lost: resend until it shows
                last_put = now
            command = request_values(seen.read())
            if command is not None and _taken(velocity, command):
                clamped = "" if command == velocity else (
                    " (clamped from " + " ".join(f"{v:g}" for v in velocity) + ")")
                print("velocity command " + " ".join(f"{v:g}" for v in command) + clamped)
                return 0
            time.sleep(0.01)
    finally:
        sub.close()
    now_text = ("; it publishes " + " ".join(f"{v:g}" for v in command)) if command else ""
    raise BarError(f"{robot} at {', '.join(endpoints)} did not take cmd_vel within "
                   f"{timeout:g} s{now_text} (is /cmd_vel in its transport.subscribe and "
                   "/velocity_command in transport.publish? a fault holds the command at 0)")
