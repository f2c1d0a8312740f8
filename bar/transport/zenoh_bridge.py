"""Bridge chosen bus topics and services to Zenoh, so other processes and machines join in.

One :class:`ZenohBridge` per process, around that process's :class:`~bar.transport.Bus`:

* **publish** topics: a callback subscription on the bus encodes each message
  (:mod:`bar.transport.codec`) and puts it on Zenoh key ``<prefix><topic>`` — in the
  publisher's thread (the control thread, for the stack), with congestion control DROP and
  express delivery, so a slow network never blocks the loop;
* **subscribe** topics: a Zenoh subscriber decodes each sample *in Zenoh's thread* and
  publishes it on the bus from there. Bus callbacks must be thread-safe for these topics
  (RemotePolicyController's is: it stamps the arrival and writes a RealtimeBuffer);
  a payload that does not decode is counted in ``decode_errors`` and dropped;
* **services**: each advertised bus service becomes a queryable at
  ``<prefix>/srv<name>``. A query is handed to one worker thread, which calls the service
  (trigger services queue the intent for the control thread and wait for its answer)
  and replies; Zenoh's threads never wait on the control loop;
* **liveliness**: :meth:`ZenohBridge.declare_alive` declares a Zenoh liveliness token
  (the policy runner does), and :meth:`ZenohBridge.watch_alive` tracks such tokens — a
  killed process's token disappears as soon as its connection drops.

A topic crosses in one direction only, so nothing echoes. Every session is opened with
multicast scouting and gossip off: it talks only to the endpoints it is given.
"""

from __future__ import annotations

import atexit
import json
import logging
import queue
import threading
import weakref
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from bar.errors import BarError
from bar.transport.bus import Bus, Subscription
from bar.transport.codec import CodecError, Reply, decode, encode, encode_reply
from bar.transport.qos import reliable
from bar.transport.spec import TransportSpec

log = logging.getLogger(__name__)
_open_bridges: weakref.WeakSet[ZenohBridge] = weakref.WeakSet()
SERVICE_TIMEOUT_S = 5.0


class TransportError(BarError):
    """Zenoh could not be opened (an endpoint in use, a bad address) or a call failed."""


def zenoh_config(listen: Sequence[str] = (), connect: Sequence[str] = (),
                 mode: str = "peer") -> Any:
    """A Zenoh config that talks only to the given endpoints."""
    import zenoh

    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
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
        subscribe: Iterable[str] = (),
        services: Iterable[str] = (),
    ) -> None:
        self.bus = bus
        self.listen = list(listen)
        self.connect = list(connect)
        self.mode = mode
        self.prefix = key_prefix
        self.publish_topics = list(publish)
        self.subscribe_topics = list(subscribe)
        both = set(self.publish_topics) & set(self.subscribe_topics)
        if both:
            raise ValueError(f"{sorted(both)} both published and subscribed")
        self.service_names = list(services)
        self.sent: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.decode_errors: Counter[str] = Counter()
        self.send_errors: Counter[str] = Counter()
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
        return cls(bus, listen=spec.listen, connect=spec.connect, key_prefix=spec.key_prefix,
                   publish=spec.publish, subscribe=spec.subscribe, services=services)

    # ---------------------------------------------------------------- lifecycle
    def open(self) -> ZenohBridge:
        """Open the Zenoh session and declare everything; raise :class:`TransportError`."""
        import zenoh

        try:
            self.session = zenoh.open(zenoh_config(self.listen, self.connect, self.mode))
        except zenoh.ZError as exc:
            where = ", ".join(self.listen + self.connect) or "(no endpoint)"
            raise TransportError(f"Zenoh could not open on {where}: {_short(exc)}") from None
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
            self._subs.append(self.bus.subscribe(topic, self._outbound(topic, zpub), reliable()))
        if self.service_names:
            self._worker = threading.Thread(target=self._serve, name="bar-zenoh-services",
                                            daemon=True)
            self._worker.start()
            for name in self.service_names:
                self._zenoh_objects.append(session.declare_queryable(
                    service_key(self.prefix, name), self._on_query(name)))
        return self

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

        def send(message: Any) -> None:
            try:
                zpub.put(encode(message))
            except Exception as exc:  # never let the bridge reach the publisher
                errors[topic] += 1
                if errors[topic] == 1:
                    log.warning("cannot send %s to Zenoh: %s", topic, exc)
                return
            sent[topic] += 1

        return send

    def _inbound(self, topic: str, publish: Callable[[Any], None]) -> Callable[[Any], None]:
        received = self.received
        errors = self.decode_errors

        def deliver(sample: Any) -> None:
            try:
                message = decode(sample.payload.to_bytes())
            except CodecError as exc:
                errors[topic] += 1
                if errors[topic] == 1 or errors[topic] % 1000 == 0:
                    log.warning("dropped %d undecodable message(s) on %s: %s", errors[topic],
                                topic, exc)
                return
            received[topic] += 1
            publish(message)

        return deliver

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


def _short(exc: Exception) -> str:
    text = str(exc)
    return text.split(" at /")[0] if " at /" in text else text


@atexit.register
def _close_all() -> None:
    """A Zenoh session left open keeps the interpreter from exiting: close them all."""
    for bridge in list(_open_bridges):
        bridge.close()
