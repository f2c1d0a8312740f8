"""Which running stack a command talks to: the options ``bar mode`` has, in one place.

``--config`` (its ``transport:`` section; default ``configs/bar_lite.yaml``) or
``--connect ENDPOINT``, and ``--timeout``. Used by ``bar status``, ``bar controllers``,
``bar hardware`` and ``bar topic``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bar.cli.mode import transport_of
from bar.cli.validate import DEFAULT_CONFIG
from bar.introspect.client import StackClient


def add_stack_options(p: argparse.ArgumentParser) -> None:
    """``--config``, ``--connect``, ``--timeout`` as ``bar mode`` has them."""
    p.add_argument("--config", default=DEFAULT_CONFIG,
                   help="robot file whose transport section says where the stack listens")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="the stack's Zenoh endpoint (default: the config's transport.listen)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the answer (default 5)")


def stack_address(args: argparse.Namespace) -> tuple[list[str], str]:
    """(endpoints, key prefix) of the stack the options name."""
    if args.connect:
        prefix = transport_of(args.config).key_prefix if Path(args.config).is_file() else "bar"
        return list(args.connect), prefix
    spec = transport_of(args.config)
    return spec.peer_endpoints(), spec.key_prefix


def client_for(args: argparse.Namespace) -> StackClient:
    """The client the command line asks for (use it as a context manager)."""
    endpoints, prefix = stack_address(args)
    return StackClient(endpoints, prefix, args.timeout)
