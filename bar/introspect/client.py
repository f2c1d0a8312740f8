"""Reach a running stack's introspection services (``bar status``, ``bar controllers`` …).

Where the stack is comes from the same options as ``bar mode``: ``--config`` (its
``transport:`` section; default ``configs/bar_lite.yaml``) or ``--connect ENDPOINT``.
:func:`add_stack_options` and :func:`stack_address` are the one place that decides it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from bar.errors import BarError
from bar.introspect.server import introspection_key


def add_stack_options(p: argparse.ArgumentParser) -> None:
    """``--config``, ``--connect``, ``--timeout`` as ``bar mode`` has them."""
    from bar.cli.validate import DEFAULT_CONFIG

    p.add_argument("--config", default=DEFAULT_CONFIG,
                   help="robot file whose transport section says where the stack listens")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="the stack's Zenoh endpoint (default: the config's transport.listen)")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the answer (default 5)")


def stack_address(args: argparse.Namespace) -> tuple[list[str], str]:
    """(endpoints, key prefix) of the stack the options name."""
    from bar.cli.mode import transport_of

    if args.connect:
        prefix = transport_of(args.config).key_prefix if Path(args.config).is_file() else "bar"
        return list(args.connect), prefix
    spec = transport_of(args.config)
    return spec.peer_endpoints(), spec.key_prefix


class StackClient:
    """A Zenoh client session to one stack; ``with StackClient(...) as c: c.ask("status")``."""

    def __init__(self, endpoints: list[str], prefix: str, timeout: float = 5.0) -> None:
        self.endpoints = endpoints
        self.prefix = prefix
        self.timeout = timeout
        self.bridge: Any = None

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> StackClient:
        """The client the command line asks for."""
        endpoints, prefix = stack_address(args)
        return cls(endpoints, prefix, args.timeout)

    def __enter__(self) -> StackClient:
        from bar.transport import Bus
        from bar.transport.zenoh_bridge import TransportError, ZenohBridge

        self.bridge = ZenohBridge(Bus(), connect=self.endpoints, mode="client",
                                  key_prefix=self.prefix)
        try:
            self.bridge.open()
        except TransportError:
            raise BarError(f"no running stack at {self.where} (start bar sim --transport or "
                           "bar run with this robot file, or give --connect ENDPOINT)") from None
        return self

    def __exit__(self, *_exc: object) -> None:
        if self.bridge is not None:
            self.bridge.close()
            self.bridge = None

    @property
    def where(self) -> str:
        """The endpoints, for messages."""
        return ", ".join(self.endpoints)

    def ask(self, verb: str, request: dict[str, Any] | None = None) -> dict[str, Any]:
        """The stack's reply ``{"ok", "message", "data"}``; BarError if nobody answered."""
        payload = json.dumps(request or {}).encode()
        for reply in self.bridge.session.get(introspection_key(self.prefix, verb),
                                             payload=payload, timeout=self.timeout):
            if reply.ok is None:
                raise BarError(f"{verb}: {reply.err.payload.to_string()}")
            try:
                answer = json.loads(reply.ok.payload.to_bytes())
            except ValueError:
                raise BarError(f"{verb}: the stack's reply is not JSON") from None
            if not isinstance(answer, dict):
                raise BarError(f"{verb}: the stack's reply is not a JSON object")
            return answer
        raise BarError(f"the stack at {self.where} did not answer {verb} within "
                       f"{self.timeout:g} s (is it a bar that serves introspection?)")
