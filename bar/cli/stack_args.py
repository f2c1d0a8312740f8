"""Which running stack a command talks to: the options ``bar mode`` has, in one place.

``--config`` (its ``transport:`` section; default ``configs/bar_lite.yaml``) or
``--connect ENDPOINT``, and ``--timeout``. Used by ``bar status``, ``bar controllers``,
``bar hardware`` and ``bar topic``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bar.cli.mode import transport_of
from bar.cli.validate import DEFAULT_CONFIG
from bar.errors import BarError
from bar.introspect.client import StackClient

if TYPE_CHECKING:
    from bar.transport.spec import TransportSpec


def add_stack_options(p: argparse.ArgumentParser) -> None:
    """``--config``, ``--connect``, ``--timeout`` as ``bar mode`` has them."""
    p.add_argument("--config", default=DEFAULT_CONFIG,
                   help="robot file whose transport section says where the stack listens")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="the stack's Zenoh endpoint (default: the config's transport.listen)")
    p.add_argument("--robot", metavar="NAME",
                   help="the robot to reach (default: the robot file's robot.name)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the answer (default 5)")


def stack_transport(args: argparse.Namespace) -> TransportSpec:
    """The transport spec of the stack the options name, its namespace resolved as
    ``bar mode`` resolves it: ``--robot``, else the file's namespace or robot name."""
    from bar.transport.spec import TransportSpec, namespace_of

    if args.connect and not Path(args.config).is_file():
        spec = TransportSpec()
    else:
        spec = transport_of(args.config)
    robot = getattr(args, "robot", None)
    if robot is not None:
        if not robot:
            raise BarError("--robot needs a robot name")
        spec = spec.model_copy(update={"namespace": namespace_of(robot)})
    return spec


def client_for(args: argparse.Namespace) -> StackClient:
    """The client the command line asks for (use it as a context manager)."""
    spec = stack_transport(args)
    endpoints = list(args.connect) if args.connect else spec.peer_endpoints()
    return StackClient(endpoints, spec.key_space(), args.timeout, auth=spec.auth)
