"""Answer introspection requests over the stack's Zenoh session.

Queryables at ``service_key(prefix, "/bar/introspect/<verb>")`` — the same key scheme as the
trigger services (``bar/srv/bar/introspect/status``), so a namespaced scheme applies to both.
A request's payload is JSON (``{}`` if empty); the reply is JSON ``{"ok", "message",
"data"}``. Zenoh's threads only queue the query; one worker thread hands the work to the
control thread (a ``before_update`` hook that does nothing while no request waits) and
waits for it with a timeout, so the loop never waits on the network and what a request
sees is one instant between two ticks. A switch that the chart must carry out is sent to
the mode manager as its intent from the worker, as ``bar mode`` does.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any

from bar.introspect import views
from bar.introspect.switch import SwitchPlan, plan_switch
from bar.runtime.loop import ControlLoop
from bar.transport.zenoh_bridge import service_key

log = logging.getLogger(__name__)
SERVICE_PREFIX = "/bar/introspect/"
VERBS = ("status", "controllers", "hardware_interfaces", "switch")
CONTROL_TIMEOUT_S = 5.0


def introspection_key(prefix: str, verb: str) -> str:
    """The Zenoh key of an introspection verb."""
    return service_key(prefix, SERVICE_PREFIX + verb)


def reply_bytes(ok: bool, message: str = "", data: Any = None) -> bytes:
    """The JSON reply."""
    return json.dumps({"ok": ok, "message": message, "data": data}).encode()


class IntrospectionServer:
    """Serves :data:`VERBS` for one loop on an open :class:`ZenohBridge`'s session."""

    def __init__(self, loop: ControlLoop, session: Any, prefix: str) -> None:
        self.loop = loop
        self.session = session
        self.prefix = prefix
        self.uptime = views.Uptime(loop)
        self.answered = 0
        self._queries: queue.Queue[Any] = queue.Queue()
        self._jobs: list[tuple[Callable[[], Any], Future[Any]]] = []
        self._jobs_lock = threading.Lock()
        self._queryables: list[Any] = []
        self._worker: threading.Thread | None = None

    def open(self) -> IntrospectionServer:
        """Declare the queryables, start the worker, hook the loop."""
        self.loop.before_update.append(self._on_tick)
        self._worker = threading.Thread(target=self._serve, name="bar-introspect", daemon=True)
        self._worker.start()
        for verb in VERBS:
            self._queryables.append(self.session.declare_queryable(
                introspection_key(self.prefix, verb), self._take(verb)))
        return self

    def close(self) -> None:
        """Undeclare, stop the worker, unhook (idempotent)."""
        for q in self._queryables:
            try:
                q.undeclare()
            except Exception:  # the session may already be closed
                log.debug("undeclaring an introspection queryable raised", exc_info=True)
        self._queryables = []
        if self._worker is not None:
            self._queries.put(None)
            self._worker.join(timeout=CONTROL_TIMEOUT_S)
            self._worker = None
        if self._on_tick in self.loop.before_update:
            self.loop.before_update.remove(self._on_tick)

    # ------------------------------------------------------------ control thread
    def _on_tick(self, _t: float) -> None:
        if not self._jobs:
            return
        with self._jobs_lock:
            jobs, self._jobs = self._jobs, []
        for job, future in jobs:
            try:
                future.set_result(job())
            except Exception as exc:  # a bug in a view must not reach the loop
                future.set_exception(exc)

    def _in_control_thread(self, job: Callable[[], Any]) -> Any:
        future: Future[Any] = Future()
        with self._jobs_lock:
            self._jobs.append((job, future))
        return future.result(timeout=CONTROL_TIMEOUT_S)

    # ----------------------------------------------------------- worker thread
    def _take(self, verb: str) -> Callable[[Any], None]:
        def take(query: Any) -> None:
            self._queries.put((verb, query))

        return take

    def _serve(self) -> None:
        while True:
            item = self._queries.get()
            if item is None:
                return
            verb, query = item
            payload = self._answer(verb, query)
            try:
                query.reply(introspection_key(self.prefix, verb), payload)
                self.answered += 1
            except Exception:
                log.warning("could not answer %s (the caller may have gone)", verb)
            del item, query  # the caller's get() completes when the query is dropped

    def _answer(self, verb: str, query: Any) -> bytes:
        try:
            raw = query.payload.to_bytes() if query.payload is not None else b""
            request = json.loads(raw) if raw else {}
            if not isinstance(request, dict):
                raise ValueError("the request is not a JSON object")
        except ValueError as exc:
            return reply_bytes(False, f"{verb}: bad request: {exc}")
        loop = self.loop
        try:
            if verb == "status":
                return reply_bytes(True, "", self._in_control_thread(
                    lambda: views.status(loop, self.uptime)))
            if verb == "controllers":
                return reply_bytes(True, "", self._in_control_thread(
                    lambda: views.controllers(loop)))
            if verb == "hardware_interfaces":
                return reply_bytes(True, "", self._in_control_thread(
                    lambda: views.hardware_interfaces(loop)))
            return self._switch(request)
        except FutureTimeout:
            return reply_bytes(False, f"{verb}: the control loop did not answer within "
                                      f"{CONTROL_TIMEOUT_S:g} s (is it running?)")
        except Exception as exc:
            log.exception("introspection %s failed", verb)
            return reply_bytes(False, f"{verb} failed: {type(exc).__name__}: {exc}")

    def _switch(self, request: dict[str, Any]) -> bytes:
        activate, deactivate = request.get("activate", []), request.get("deactivate", [])
        if not (isinstance(activate, list) and isinstance(deactivate, list)
                and all(isinstance(n, str) for n in activate + deactivate)):
            return reply_bytes(False, "switch: activate and deactivate must be lists of names")
        strict = bool(request.get("strict", False))
        plan: SwitchPlan = self._in_control_thread(
            lambda: plan_switch(self.loop, activate, deactivate, strict))
        if plan.intent:
            result = self.loop.stack.mode_manager.trigger(plan.intent)
            plan.ok = bool(result.success)
            plan.message = f"through the chart as {plan.intent.upper()}: {result.message}"
        return reply_bytes(plan.ok, plan.message, plan.as_dict())
