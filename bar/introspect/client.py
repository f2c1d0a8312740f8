"""Reach a running stack's introspection services (``bar status``, ``bar controllers`` …).

Where the stack is (its endpoints and key prefix) is the command line's business:
:mod:`bar.cli.stack_args` decides it, with the same options as ``bar mode``.
"""

from __future__ import annotations

import json
from typing import Any

from bar.errors import BarError
from bar.introspect.server import introspection_key


class StackClient:
    """A Zenoh client session to one stack; ``with StackClient(...) as c: c.ask("status")``."""

    def __init__(self, endpoints: list[str], prefix: str, timeout: float = 5.0,
                 auth: Any = None) -> None:
        self.endpoints = endpoints
        self.prefix = prefix
        """The stack's key space, ``bar/<robot>`` (:meth:`TransportSpec.key_space`)."""
        self.timeout = timeout
        self.auth = auth
        """The robot file's ``transport.auth``: the credentials this client presents."""
        self.bridge: Any = None

    def __enter__(self) -> StackClient:
        from bar.transport import Bus
        from bar.transport.zenoh_bridge import TransportError, ZenohBridge

        self.bridge = ZenohBridge(Bus(), connect=self.endpoints, mode="client",
                                  key_prefix=self.prefix, auth=self.auth)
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
