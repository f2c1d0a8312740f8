"""The in-process topic bus.

Two kinds of subscription, as in an rclcpp executor:

* a *callback* subscription runs its callback in the publisher's thread, at publish time
  (a transport thread for messages from Zenoh; the control thread for local publishers);
* a *queued* subscription keeps the last ``qos.depth`` messages for its owner to ``take()``
  when it polls, so a 50 Hz mode manager never runs inside a 500 Hz publisher.

Transient-local publishers keep their last ``depth`` messages for subscribers that join
later, which is how the mode manager sees ``is_finished`` from a standby controller that
published before the mode manager subscribed.

A subscription may be *idle*: its owner (a controller, named with :meth:`Bus.owned_by`
while it subscribes) is not running. A high-rate publisher that can build its current
message at any moment registers that with :meth:`Bus.provide` and asks
:attr:`Publisher.has_readers` instead of ``has_subscribers``: it builds nothing while only
idle subscriptions listen, and a subscription that wakes (:meth:`Bus.set_idle`) is handed
the current message at once, so its owner starts with the newest value as if every one
had been delivered. The control loop's ``/imu/data`` works this way: an inactive policy
controller's subscription costs no message per tick.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from collections import deque
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

from bar.qos import Durability, QoS, reliable

T = TypeVar("T")
log = logging.getLogger(__name__)


class Subscription(Generic[T]):
    """A subscriber's end of a topic; queued subscriptions are polled with :meth:`take`."""

    def __init__(
        self, bus: Bus, topic: str, qos: QoS, callback: Callable[[T], None] | None
    ) -> None:
        self.topic = topic
        self.qos = qos
        self._bus = bus
        self._callback = callback
        self._queue: deque[T] = deque(maxlen=qos.depth)
        self.dropped = 0
        self.owner, self.idle = bus._owner_of_new()
        """Who subscribed (see :meth:`Bus.owned_by`), and whether it reads now (change it
        through :meth:`Bus.set_idle`, which keeps the bus's count of readers)."""

    def _deliver(self, message: T) -> None:
        if self._callback is not None:
            try:
                self._callback(message)
            except Exception:
                # One broken subscriber must not stop delivery to the others, nor the publisher.
                log.exception("subscriber of %s raised; message dropped", self.topic)
            return
        if len(self._queue) == self._queue.maxlen:
            self.dropped += 1
        self._queue.append(message)

    def take(self) -> list[T]:
        """Every queued message, oldest first, emptying the queue."""
        out: list[T] = []
        while self._queue:
            out.append(self._queue.popleft())
        return out

    def take_latest(self) -> T | None:
        """The newest queued message (dropping older ones), or None."""
        latest: T | None = None
        while self._queue:
            latest = self._queue.popleft()
        return latest

    def close(self) -> None:
        """Stop receiving."""
        self._bus._remove(self)


class Publisher(Generic[T]):
    """A publisher's end of a topic."""

    def __init__(self, bus: Bus, topic: str, qos: QoS) -> None:
        self.topic = topic
        self.qos = qos
        self._bus = bus

    def publish(self, message: T) -> None:
        """Deliver ``message`` to every current subscriber (and latch it if transient-local)."""
        self._bus._publish(self.topic, self.qos, message)

    @property
    def has_subscribers(self) -> bool:
        """Whether anyone listens: lets a 500 Hz publisher skip building a message nobody reads."""
        return bool(self._bus._subs.get(self.topic) or self._bus._taps)

    @property
    def has_readers(self) -> bool:
        """Whether anyone reads now: a tap or a subscription that is not idle.

        Only for a topic with a :meth:`Bus.provide` source, so that a subscription skipped
        while idle gets the current message when it wakes.
        """
        bus = self._bus
        return bool(bus._taps) or self.topic in bus._read_topics


class Bus:
    """Topics by name, within one process. Thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._subs: dict[str, list[Subscription[Any]]] = {}
        self._latched: dict[str, deque[Any]] = {}
        self._taps: list[Callable[[str, Any], None]] = []
        self._services: dict[str, Callable[[Any], Any]] = {}
        self._providers: dict[str, Callable[[], Any]] = {}
        self._read_topics: frozenset[str] = frozenset()
        """Topics with a subscription that is not idle (kept by :meth:`_recount`)."""
        self._owner: tuple[str, bool, int] | None = None
        """(owner, idle, thread) while :meth:`owned_by` is open."""

    def publisher(self, topic: str, qos: QoS | None = None) -> Publisher[Any]:
        """A publisher on ``topic``."""
        return Publisher(self, topic, qos or reliable())

    def subscribe(
        self,
        topic: str,
        callback: Callable[[Any], None] | None = None,
        qos: QoS | None = None,
    ) -> Subscription[Any]:
        """Subscribe; with no ``callback`` the subscription is queued (poll it with ``take``)."""
        qos = qos or reliable()
        sub: Subscription[Any] = Subscription(self, topic, qos, callback)
        with self._lock:
            self._subs[topic] = [*self._subs.get(topic, []), sub]
            backlog = list(self._latched.get(topic, ()))
            self._recount()
        if qos.durability is Durability.TRANSIENT_LOCAL:
            for message in backlog:
                sub._deliver(message)
        return sub

    @contextlib.contextmanager
    def owned_by(self, owner: str, idle: bool) -> Iterator[None]:
        """Subscriptions this thread makes inside the block belong to ``owner`` (a
        controller's name), idle or not; :meth:`set_idle` changes them later."""
        previous = self._owner
        self._owner = (owner, idle, threading.get_ident())
        try:
            yield
        finally:
            self._owner = previous

    def _owner_of_new(self) -> tuple[str | None, bool]:
        owner = self._owner
        if owner is None or owner[2] != threading.get_ident():
            return None, False
        return owner[0], owner[1]

    def set_idle(self, owner: str, idle: bool) -> None:
        """Mark ``owner``'s subscriptions idle or reading; one that wakes on a topic with a
        :meth:`provide` source gets the current message before this returns."""
        with self._lock:
            mine = [sub for subs in self._subs.values() for sub in subs if sub.owner == owner]
        woke = [sub for sub in mine if sub.idle and not idle]
        with self._lock:
            for sub in mine:
                sub.idle = idle
            self._recount()
        for sub in woke:
            source = self._providers.get(sub.topic)
            if source is not None:
                sub._deliver(source())

    def provide(self, topic: str, current: Callable[[], Any]) -> None:
        """``current()`` builds ``topic``'s message now; see the module docstring."""
        with self._lock:
            self._providers[topic] = current

    def tap(self, observer: Callable[[str, Any], None]) -> None:
        """See every message on every topic (for recorders and bridges)."""
        with self._lock:
            self._taps = [*self._taps, observer]

    def latest(self, topic: str) -> Any | None:
        """The last latched message on a transient-local topic, or None."""
        with self._lock:
            kept = self._latched.get(topic)
            return kept[-1] if kept else None

    def advertise(self, name: str, handler: Callable[[Any], Any]) -> None:
        """Offer a service: ``call(name, request)`` runs ``handler(request)`` (any thread)."""
        with self._lock:
            if name in self._services:
                raise ValueError(f"service {name} is already advertised")
            self._services[name] = handler

    def services(self) -> list[str]:
        """Names of the advertised services, sorted."""
        with self._lock:
            return sorted(self._services)

    def call(self, name: str, request: Any = None) -> Any:
        """Call a service; raise LookupError naming the known ones if there is none."""
        with self._lock:
            handler = self._services.get(name)
            known = sorted(self._services)
        if handler is None:
            raise LookupError(f"no service {name!r}; advertised: {known}")
        return handler(request)

    def _publish(self, topic: str, qos: QoS, message: Any) -> None:
        if qos.durability is Durability.TRANSIENT_LOCAL:
            with self._lock:
                kept = self._latched.get(topic)
                if kept is None or kept.maxlen != qos.depth:
                    kept = self._latched[topic] = deque(kept or (), maxlen=qos.depth)
                kept.append(message)
        # Lists are replaced, never mutated, so iterating a snapshot needs no lock.
        for sub in self._subs.get(topic, ()):
            sub._deliver(message)
        for observer in self._taps:
            try:
                observer(topic, message)
            except Exception:
                # Like a subscriber: a broken recorder or bridge must not reach the publisher.
                log.exception("tap %r raised on %s; message not recorded", observer, topic)

    def _remove(self, sub: Subscription[Any]) -> None:
        with self._lock:
            self._subs[sub.topic] = [s for s in self._subs.get(sub.topic, []) if s is not sub]
            self._recount()

    def _recount(self) -> None:
        """Refresh ``_read_topics`` (under the lock; after any change of who reads)."""
        self._read_topics = frozenset(
            topic for topic, subs in self._subs.items() if any(not s.idle for s in subs))
