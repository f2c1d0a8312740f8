"""Bridge chosen bus topics and services to Zenoh, so other processes and machines join in.

One :class:`ZenohBridge` per process, around that process's :class:`~bar.transport.Bus`:

* **publish** topics: a callback subscription on the bus encodes each message
  (:mod:`bar.transport.codec`) and puts it on Zenoh key ``<prefix><topic>`` — in the
  publisher's thread (the control thread, for the stack), with congestion control DROP and
  express delivery, so a slow network never blocks the loop;
* **subscribe** topics: a Zenoh subscriber checks and decodes each sample *in Zenoh's
  thread* and publishes the finished message on the bus from there, so no decoding ever
  runs in the control thread's time. Bus callbacks must be thread-safe for these topics
  (RemotePolicyController's is: it stamps the arrival and writes a RealtimeBuffer; the
  mode manager's /joy subscription is a queue it polls). Each topic takes one message
  type (:mod:`bar.transport.topics`); before decoding, a payload larger than its type's
  limit is dropped on its length alone, then one whose type byte is another type, then one
  that does not decode. Each is counted in :attr:`ZenohBridge.rejected` (topic → reason:
  ``too_large``, ``wrong_type``, ``malformed``) and never delivered;
* **services**: each advertised bus service becomes a queryable at
  ``<prefix>/srv<name>``. A query is handed to one worker thread, which calls the service
  (trigger services queue the intent for the control thread and wait for its answer)
  and replies; Zenoh's threads never wait on the control loop;
* **liveliness**: :meth:`ZenohBridge.declare_alive` declares a Zenoh liveliness token
  (the policy runner does), and :meth:`ZenohBridge.watch_alive` tracks such tokens — a
  killed process's token disappears as soon as its connection drops;
* **resend**: :meth:`ZenohBridge.resend` puts the last payload sent on each of some publish
  topics again, to Zenoh only (no bus subscriber sees it twice). ``bar sim``'s lockstep
  uses it when an answer is late: a put with congestion control DROP may have been lost;
* **gates**: :meth:`ZenohBridge.gate` lets a publish topic's messages out only when a
  predicate says so (``bar sim`` sends its runner process only the states it steps on).

A topic crosses in one direction only, so nothing echoes. Every session is opened with
multicast scouting and gossip off: it talks only to the endpoints it is given, and with
``auth``/``access`` (:mod:`bar.transport.security`) only to peers that prove who they are,
letting in only the puts they may make. The stack's bridge adds a ``transport`` status to
``/diagnostics`` each time the loop publishes its own, and :func:`bridge_counters` gives
the counters of the open bridges of a bus for a run's summary.
"""

from __future__ import annotations

import atexit
import json
import logging
import queue
import re
import threading
import weakref
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from bar.errors import BarError
from bar.msgs import DiagnosticArray
from bar.qos import reliable
from bar.topics import DIAGNOSTICS
from bar.transport.bus import Bus, Subscription
from bar.transport.codec import (
    MAX_PAYLOAD_BYTES,
    CodecError,
    Reply,
    decode,
    encode,
    encode_reply,
    message_type,
)
from bar.transport.diagnostics import transport_status
from bar.transport.security import AccessRule, AuthSpec, access_control, apply_auth
from bar.transport.spec import TransportSpec
from bar.transport.topics import topic_types

log = logging.getLogger(__name__)
_open_bridges: weakref.WeakSet[ZenohBridge] = weakref.WeakSet()
SERVICE_TIMEOUT_S = 5.0
REJECT_REASONS = ("too_large", "wrong_type", "malformed")
"""Why an inbound sample was dropped, in the order they are checked."""
TRANSPORT_STATUS = "transport"
_IN_USE = re.compile(r"bound to (\S+?):? *\[.*Address already in use")


class TransportError(BarError):
    """Zenoh could not be opened (an endpoint in use, a bad address) or a call failed."""


def zenoh_config(listen: Sequence[str] = (), connect: Sequence[str] = (),
                 mode: str = "peer", auth: AuthSpec | None = None,
                 acl: dict[str, Any] | None = None) -> Any:
    """A Zenoh config that talks only to the given endpoints (ValueError: a missing file)."""
    import zenoh

    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    apply_auth(config, auth)
    if acl is not None:
        config.insert_json5("access_control", json.dumps(acl))
    return config


def topic_key(prefix: str, topic: str) -> str:
    """``/lite/joint_states`` → ``bar/lite/joint_states``."""
    return prefix + "/" + topic.strip("/")


def service_key(prefix: str, name: str) -> str:
    """``/bar/mode/damp`` → ``bar/srv/bar/mode/damp``."""
    return prefix + "/srv/" + name.strip("/")


def alive_key(prefix: str, name: str) -> str:
    """Liveliness key of a process called ``name``."""
    return prefix + "/alive/" + name.strip("/")


class ZenohBridge:
    """Topics and services between one bus and Zenoh. ``open()`` it, ``close()`` it."""

    def __init__(
        self,
        bus: Bus,
        *,
        listen: Sequence[str] = (),
        connect: Sequence[str] = (),
        mode: str = "peer",
        key_prefix: str = "bar",
        publish: Iterable[str] = (),
        subscribe: Iterable[str] | Mapping[str, str | type] = (),
        services: Iterable[str] = (),
        types: Mapping[str, str] | None = None,
        limits: Mapping[str, int] | None = None,
        auth: AuthSpec | None = None,
        access: Sequence[AccessRule] = (),
        diagnostics: bool = False,
    ) -> None:
        """``subscribe`` is a list of topics (types known or in ``types``) or topic → type.

        ``limits`` overrides :data:`~bar.transport.codec.MAX_PAYLOAD_BYTES` per type name;
        ``diagnostics`` adds this bridge's counters to the bus's ``/diagnostics``.
        """
        self.bus = bus
        self.listen = list(listen)
        self.connect = list(connect)
        self.mode = mode
        self.prefix = key_prefix
        self.publish_topics = list(publish)
        both = set(self.publish_topics) & set(subscribe)
        if both:
            raise ValueError(f"{sorted(both)} both published and subscribed")
        try:
            self.topic_types = topic_types(subscribe, types)
        except ValueError as exc:
            raise TransportError(str(exc)) from None
        self.subscribe_topics = list(self.topic_types)
        self.service_names = list(services)
        self.limits = MAX_PAYLOAD_BYTES | dict(limits or {})
        self.auth = auth
        self.access = list(access)
        self.diagnostics = diagnostics
        self.sent: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.rejected: dict[str, Counter[str]] = {t: Counter() for t in self.subscribe_topics}
        """Inbound samples dropped: topic → reason (:data:`REJECT_REASONS`) → count."""
        self.send_errors: Counter[str] = Counter()
        self.resent: Counter[str] = Counter()
        """Payloads put again by :meth:`resend`, per topic (not in :attr:`sent`)."""
        self._last_sent: dict[str, bytes] = {}
        self._zpubs: dict[str, Any] = {}
        self._gates: dict[str, Callable[[Any], bool]] = {}
        self._put_now: dict[str, Callable[[Any], None]] = {}
        self.session: Any = None
        self._subs: list[Subscription[Any]] = []
        self._zenoh_objects: list[Any] = []
        self._queries: queue.Queue[Any] = queue.Queue()
        self._worker: threading.Thread | None = None
        self._alive: dict[str, set[str]] = {}
        self._alive_lock = threading.Lock()
        self._alive_changed = threading.Condition(self._alive_lock)

    @classmethod
    def for_stack(cls, bus: Bus, spec: TransportSpec) -> ZenohBridge:
        """The stack's side: listen, publish state, take commands, serve triggers."""
        services = bus.services() if spec.services else []
        return cls(bus, listen=spec.listen, connect=spec.connect, key_prefix=spec.key_space(),
                   publish=spec.publish, subscribe=spec.subscribe, services=services,
                   types=spec.types, limits=spec.payload_limits(), auth=spec.auth,
                   access=spec.access, diagnostics=True)

    @property
    def decode_errors(self) -> Counter[str]:
        """Per topic, samples dropped because they did not decode (``malformed``)."""
        return Counter({t: c["malformed"] for t, c in self.rejected.items() if c["malformed"]})

    def counters(self) -> dict[str, Any]:
        """Sent, received and rejected counts, JSON-ready (for a run's summary)."""
        return {
            "key_space": self.prefix,
            "sent": dict(self.sent),
            "received": dict(self.received),
            "rejected": {t: dict(c) for t, c in self.rejected.items() if c},
            "send_errors": dict(self.send_errors),
            "resent": dict(self.resent),
        }

    # ---------------------------------------------------------------- lifecycle
    def open(self) -> ZenohBridge:
        """Open the Zenoh session and declare everything; raise :class:`TransportError`."""
        import zenoh

        acl = None
        if self.access:
            acl = access_control(self.access, lambda t: topic_key(self.prefix, t),
                                 lambda s: service_key(self.prefix, s))
        try:
            config = zenoh_config(self.listen, self.connect, self.mode, self.auth, acl)
        except ValueError as exc:
            raise TransportError(f"transport: {exc}") from None
        try:
            self.session = zenoh.open(config)
        except zenoh.ZError as exc:
            raise TransportError(self._open_error(_short(exc))) from None
        _open_bridges.add(self)
        session = self.session
        for topic in self.subscribe_topics:
            pub = self.bus.publisher(topic, reliable())
            self._zenoh_objects.append(
                session.declare_subscriber(topic_key(self.prefix, topic),
                                           self._inbound(topic, pub.publish)))
        for topic in self.publish_topics:
            zpub = session.declare_publisher(
                topic_key(self.prefix, topic),
                congestion_control=zenoh.CongestionControl.DROP, express=True)
            self._zenoh_objects.append(zpub)
            self._zpubs[topic] = zpub
            self._subs.append(self.bus.subscribe(topic, self._outbound(topic, zpub), reliable()))
        if self.service_names:
            self._worker = threading.Thread(target=self._serve, name="bar-zenoh-services",
                                            daemon=True)
            self._worker.start()
            for name in self.service_names:
                self._zenoh_objects.append(session.declare_queryable(
                    service_key(self.prefix, name), self._on_query(name)))
        if self.diagnostics:
            self._subs.append(self.bus.subscribe(DIAGNOSTICS.name, self._on_diagnostics,
                                                 DIAGNOSTICS.qos))
        return self

    def _open_error(self, text: str) -> str:
        used = _IN_USE.search(text)
        if used:
            return (f"{used.group(1)} is already in use (another bar stack or a Zenoh router "
                    "listens there): give this robot's transport.listen another port")
        where = ", ".join(self.listen + self.connect) or "(no endpoint)"
        return f"Zenoh could not open on {where}: {text}"

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        for sub in self._subs:
            sub.close()
        self._subs = []
        if self._worker is not None:
            self._queries.put(None)
            self._worker.join(timeout=SERVICE_TIMEOUT_S)
            self._worker = None
        self._zenoh_objects = []
        self._zpubs = {}
        self._put_now = {}
        if self.session is not None:
            try:
                self.session.close()
            except Exception:  # closing a session whose peer vanished may complain
                log.debug("closing the Zenoh session raised", exc_info=True)
            self.session = None
        _open_bridges.discard(self)

    def __enter__(self) -> ZenohBridge:
        return self.open()

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ topics
    def _outbound(self, topic: str, zpub: Any) -> Callable[[Any], None]:
        sent = self.sent
        errors = self.send_errors
        last = self._last_sent
        gates = self._gates

        def send(message: Any) -> None:
            keep = gates.get(topic)
            if keep is not None and not keep(message):
                return
            put(message)

        def put(message: Any) -> None:
            try:
                data = encode(message)
                zpub.put(data)
            except Exception as exc:  # never let the bridge reach the publisher
                errors[topic] += 1
                if errors[topic] == 1:
                    log.warning("cannot send %s to Zenoh: %s", topic, exc)
                return
            last[topic] = data  # kept for resend(): the bytes, no copy of the message
            sent[topic] += 1

        self._put_now[topic] = put
        return send

    def send_now(self, topic: str, message: Any) -> bool:
        """Send ``message`` on publish topic ``topic`` to Zenoh only, past its gate; sent?

        For a gate that held a message back and finds it wanted after all; call it from the
        thread that publishes ``topic``, as :meth:`resend`.
        """
        put = self._put_now.get(topic)
        if put is None:
            return False
        put(message)
        return True

    def gate(self, topic: str, keep: Callable[[Any], bool] | None) -> None:
        """Send ``topic``'s messages to Zenoh only when ``keep(message)`` (None: all again).

        ``keep`` runs in the publisher's thread, on every message: keep it cheap.
        """
        if keep is None:
            self._gates.pop(topic, None)
        else:
            self._gates[topic] = keep

    def resend(self, topics: Iterable[str]) -> int:
        """Put the last payload sent on each of ``topics`` again, in that order; how many.

        Only to Zenoh: the bus's own subscribers (a recorder, say) do not see it twice.
        Call it from the thread that publishes those topics (the control thread, for the
        stack), so that no newer message is sent in between. A topic not published or not
        sent yet is skipped.
        """
        done = 0
        for topic in topics:
            data = self._last_sent.get(topic)
            zpub = self._zpubs.get(topic)
            if data is None or zpub is None:
                continue
            try:
                zpub.put(data)
            except Exception as exc:  # as send(): never reach the caller
                self.send_errors[topic] += 1
                log.warning("cannot resend %s to Zenoh: %s", topic, exc)
                continue
            self.resent[topic] += 1
            done += 1
        return done

    def _inbound(self, topic: str, publish: Callable[[Any], None]) -> Callable[[Any], None]:
        received = self.received
        rejected = self.rejected[topic]
        expected = self.topic_types[topic]
        limit = self.limits[expected]

        def reject(reason: str, detail: str) -> None:
            rejected[reason] += 1
            n = rejected[reason]
            if n == 1 or n % 1000 == 0:  # a flood must not become a flood of log lines
                log.warning("dropped %d %s message(s) on %s: %s", n, reason, topic, detail)

        def deliver(sample: Any) -> None:
            # Runs in Zenoh's thread. Cheapest checks first: the length needs no copy.
            payload = sample.payload
            size = len(payload)
            if size > limit:
                reject("too_large", f"{size} bytes, {expected} limit {limit}")
                return
            data = payload.to_bytes()
            try:
                kind = message_type(data)
                if kind != expected:
                    reject("wrong_type", f"a {kind}, expected {expected}")
                    return
                message = decode(data)
            except CodecError as exc:
                reject("malformed", str(exc))
                return
            received[topic] += 1
            publish(message)

        return deliver

    def _on_diagnostics(self, array: Any) -> None:
        """The loop published its /diagnostics: publish the transport's alongside."""
        if any(s.name == TRANSPORT_STATUS for s in array.status):
            return  # ours (publishing below calls back here)
        self.bus.publisher(DIAGNOSTICS.name, DIAGNOSTICS.qos).publish(
            DiagnosticArray(array.header, [transport_status(TRANSPORT_STATUS, self.counters())]))

    # ---------------------------------------------------------------- services
    def _on_query(self, name: str) -> Callable[[Any], None]:
        def take(query: Any) -> None:
            self._queries.put((name, query))

        return take

    def _serve(self) -> None:
        while True:
            item = self._queries.get()
            if item is None:
                return
            self._answer(*item)
            # The query is finalised (and the caller's get() completes) only when the last
            # reference to it goes, so keep none.
            del item

    def _answer(self, name: str, query: Any) -> None:
        try:
            result = self.bus.call(name, None)
            payload = encode_reply(bool(result.success), str(result.message))
        except Exception as exc:
            payload = encode_reply(False, f"{name} failed: {type(exc).__name__}: {exc}")
        try:
            query.reply(service_key(self.prefix, name), payload)
        except Exception:
            log.warning("could not answer %s (the caller may have gone)", name)

    def call(self, name: str, timeout: float = SERVICE_TIMEOUT_S) -> Reply | None:
        """Call service ``name`` on whoever serves it; None if nobody answered."""
        if self.session is None:
            raise TransportError("the bridge is not open")
        for reply in self.session.get(service_key(self.prefix, name), timeout=timeout):
            if reply.ok is not None:
                try:
                    result = decode(reply.ok.payload.to_bytes())
                except CodecError as exc:
                    raise TransportError(f"{name}: the reply is not a bar reply: {exc}") from None
                if isinstance(result, Reply):
                    return result
                raise TransportError(f"{name}: the reply is a {type(result).__name__}")
            raise TransportError(f"{name}: {reply.err.payload.to_string()}")
        return None

    # -------------------------------------------------------------- liveliness
    def declare_alive(self, name: str) -> None:
        """Tell every peer that ``name`` is up, until this bridge closes or the process dies."""
        self._zenoh_objects.append(
            self.session.liveliness().declare_token(alive_key(self.prefix, name)))

    def watch_alive(self, name: str) -> None:
        """Track the liveliness token of ``name`` (see :meth:`is_alive`)."""
        import zenoh

        key = alive_key(self.prefix, name)
        self._alive.setdefault(key, set())

        def changed(sample: Any) -> None:
            with self._alive_changed:
                holders = self._alive.setdefault(key, set())
                if sample.kind == zenoh.SampleKind.PUT:
                    holders.add(str(sample.key_expr))
                else:
                    holders.discard(str(sample.key_expr))
                self._alive_changed.notify_all()

        self._zenoh_objects.append(
            self.session.liveliness().declare_subscriber(key, changed, history=True))

    def is_alive(self, name: str) -> bool:
        """Whether a process holding ``name``'s token is connected (needs :meth:`watch_alive`)."""
        with self._alive_lock:
            return bool(self._alive.get(alive_key(self.prefix, name)))

    def wait_alive(self, name: str, timeout: float, alive: bool = True) -> bool:
        """Wait until ``name`` is (or, with ``alive=False``, is no longer) up; the outcome."""
        key = alive_key(self.prefix, name)
        with self._alive_changed:
            return self._alive_changed.wait_for(
                lambda: bool(self._alive.get(key)) == alive, timeout=timeout)


def bridge_counters(bus: Bus) -> dict[str, Any]:
    """The :meth:`ZenohBridge.counters` of every open bridge on ``bus`` (by key space)."""
    return {b.prefix: b.counters() for b in list(_open_bridges) if b.bus is bus}


def _short(exc: Exception) -> str:
    text = str(exc)
    return text.split(" at /")[0] if " at /" in text else text


@atexit.register
def _close_all() -> None:
    """A Zenoh session left open keeps the interpreter from exiting: close them all."""
    for bridge in list(_open_bridges):
        bridge.close()
