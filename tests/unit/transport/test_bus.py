"""The in-process bus: queued and callback subscriptions, depth, durability, close, taps."""

from __future__ import annotations

import logging
import threading
from typing import Any

import pytest

from bar.transport import Bus, Durability, QoS, latched, reliable


@pytest.fixture
def bus() -> Bus:
    return Bus()


# --------------------------------------------------------------------------- queued


def test_queued_subscription_returns_messages_oldest_first_and_empties(bus: Bus) -> None:
    sub = bus.subscribe("/t", qos=reliable(10))
    pub = bus.publisher("/t")
    for i in range(3):
        pub.publish(i)
    assert sub.take() == [0, 1, 2]
    assert sub.take() == []


def test_queued_subscription_keeps_only_the_last_depth_messages_and_counts_drops(
    bus: Bus,
) -> None:
    sub = bus.subscribe("/t", qos=reliable(4))
    pub = bus.publisher("/t")
    for i in range(10):
        pub.publish(i)
    assert sub.take() == [6, 7, 8, 9]
    assert sub.dropped == 6


def test_no_drop_is_counted_while_the_queue_has_room(bus: Bus) -> None:
    sub = bus.subscribe("/t", qos=reliable(4))
    pub = bus.publisher("/t")
    for i in range(4):
        pub.publish(i)
    assert sub.dropped == 0
    sub.take()
    for i in range(4):
        pub.publish(i)
    assert sub.dropped == 0
    assert sub.take() == [0, 1, 2, 3]


def test_each_queued_subscription_has_its_own_depth_and_drop_count(bus: Bus) -> None:
    shallow = bus.subscribe("/t", qos=reliable(1))
    deep = bus.subscribe("/t", qos=reliable(5))
    pub = bus.publisher("/t")
    for i in range(5):
        pub.publish(i)
    assert shallow.take() == [4]
    assert shallow.dropped == 4
    assert deep.take() == [0, 1, 2, 3, 4]
    assert deep.dropped == 0


def test_take_latest_returns_the_newest_message_and_empties_the_queue(bus: Bus) -> None:
    sub = bus.subscribe("/t", qos=reliable(10))
    pub = bus.publisher("/t")
    assert sub.take_latest() is None
    for i in range(3):
        pub.publish(i)
    assert sub.take_latest() == 2
    assert sub.take_latest() is None
    assert sub.take() == []


def test_subscribers_receive_the_published_object_itself(bus: Bus) -> None:
    sub = bus.subscribe("/t")
    message = {"payload": [1, 2, 3]}
    bus.publisher("/t").publish(message)
    assert sub.take()[0] is message


def test_topics_are_independent(bus: Bus) -> None:
    a = bus.subscribe("/a")
    b = bus.subscribe("/b")
    bus.publisher("/a").publish("for a")
    assert a.take() == ["for a"]
    assert b.take() == []


def test_default_qos_of_publisher_and_subscription_is_reliable_volatile_depth_10(
    bus: Bus,
) -> None:
    pub = bus.publisher("/t")
    sub = bus.subscribe("/t")
    assert pub.qos == QoS(depth=10, durability=Durability.VOLATILE)
    assert sub.qos == QoS(depth=10, durability=Durability.VOLATILE)


# ----------------------------------------------------------------------- durability


def test_volatile_late_subscriber_gets_nothing_published_before_it_joined(bus: Bus) -> None:
    pub = bus.publisher("/t", reliable(10))
    pub.publish("early")
    late = bus.subscribe("/t", qos=reliable(10))
    assert late.take() == []
    assert bus.latest("/t") is None
    pub.publish("on time")
    assert late.take() == ["on time"]


def test_transient_local_late_subscriber_gets_the_last_message(bus: Bus) -> None:
    pub = bus.publisher("/standby/state", latched())
    for i in range(3):
        pub.publish(i)
    late = bus.subscribe("/standby/state", qos=latched())
    assert late.take() == [2]


def test_transient_local_keeps_the_last_depth_messages_in_order(bus: Bus) -> None:
    pub = bus.publisher("/t", latched(depth=3))
    for i in range(5):
        pub.publish(i)
    late = bus.subscribe("/t", qos=latched(depth=3))
    assert late.take() == [2, 3, 4]


def test_late_subscriber_with_smaller_depth_gets_only_what_fits(bus: Bus) -> None:
    pub = bus.publisher("/t", latched(depth=3))
    for i in range(5):
        pub.publish(i)
    late = bus.subscribe("/t", qos=latched(depth=1))
    assert late.take() == [4]


def test_every_late_transient_local_subscriber_gets_the_backlog(bus: Bus) -> None:
    bus.publisher("/t", latched()).publish("kept")
    first = bus.subscribe("/t", qos=latched())
    second = bus.subscribe("/t", qos=latched())
    assert first.take() == ["kept"]
    assert second.take() == ["kept"]


def test_volatile_subscriber_of_a_transient_local_topic_gets_no_backlog(bus: Bus) -> None:
    # As in ROS 2: the subscription's durability decides whether it asks for history.
    bus.publisher("/t", latched()).publish("kept")
    volatile = bus.subscribe("/t", qos=reliable())
    assert volatile.take() == []


def test_transient_local_callback_subscriber_gets_the_backlog_at_subscribe(bus: Bus) -> None:
    bus.publisher("/t", latched()).publish("kept")
    got: list[Any] = []
    bus.subscribe("/t", got.append, latched())
    assert got == ["kept"]


def test_latest_returns_the_last_latched_message(bus: Bus) -> None:
    assert bus.latest("/t") is None
    pub = bus.publisher("/t", latched())
    pub.publish("a")
    pub.publish("b")
    assert bus.latest("/t") == "b"


def test_transient_local_subscriber_also_receives_live_messages(bus: Bus) -> None:
    pub = bus.publisher("/t", latched())
    pub.publish("old")
    sub = bus.subscribe("/t", qos=latched(depth=5))
    pub.publish("new")
    assert sub.take() == ["old", "new"]


# ------------------------------------------------------------------------ callbacks


def test_callback_runs_at_publish_time_in_the_publishers_thread(bus: Bus) -> None:
    seen: list[tuple[Any, int]] = []
    bus.subscribe("/t", lambda m: seen.append((m, threading.get_ident())))
    pub = bus.publisher("/t")

    pub.publish("main")
    assert seen == [("main", threading.get_ident())]  # already delivered when publish returns

    other: list[int] = []

    def publish_from_thread() -> None:
        other.append(threading.get_ident())
        pub.publish("thread")

    t = threading.Thread(target=publish_from_thread)
    t.start()
    t.join()
    assert seen[1] == ("thread", other[0])


def test_callback_subscription_queues_nothing(bus: Bus) -> None:
    got: list[Any] = []
    sub = bus.subscribe("/t", got.append, reliable(1))
    pub = bus.publisher("/t")
    for i in range(5):
        pub.publish(i)
    assert got == [0, 1, 2, 3, 4]
    assert sub.take() == []
    assert sub.dropped == 0


def test_raising_callback_does_not_stop_other_subscribers_nor_the_publisher(
    bus: Bus, caplog: pytest.LogCaptureFixture
) -> None:
    before: list[Any] = []
    after: list[Any] = []

    def broken(message: Any) -> None:
        raise RuntimeError("subscriber bug")

    bus.subscribe("/t", before.append)
    bus.subscribe("/t", broken)
    bus.subscribe("/t", after.append)
    queued = bus.subscribe("/t")
    with caplog.at_level(logging.ERROR, logger="bar.transport.bus"):
        bus.publisher("/t").publish("m")  # must not raise
    assert before == ["m"]
    assert after == ["m"]
    assert queued.take() == ["m"]
    assert any("/t" in r.getMessage() and r.exc_info for r in caplog.records)


def test_raising_callback_keeps_receiving_later_messages(bus: Bus) -> None:
    calls: list[Any] = []

    def flaky(message: int) -> None:
        calls.append(message)
        if message == 0:
            raise ValueError("first one fails")

    bus.subscribe("/t", flaky)
    pub = bus.publisher("/t")
    pub.publish(0)
    pub.publish(1)
    assert calls == [0, 1]


def test_raising_callback_on_backlog_does_not_fail_subscribe(bus: Bus) -> None:
    bus.publisher("/t", latched()).publish("kept")

    def broken(message: Any) -> None:
        raise RuntimeError("subscriber bug")

    sub = bus.subscribe("/t", broken, latched())
    assert sub.topic == "/t"


def test_subscriber_closing_itself_inside_its_callback_does_not_skip_the_others(
    bus: Bus,
) -> None:
    got: list[Any] = []
    holder: dict[str, Any] = {}

    def once(message: Any) -> None:
        got.append(("once", message))
        holder["sub"].close()

    holder["sub"] = bus.subscribe("/t", once)
    bus.subscribe("/t", lambda m: got.append(("other", m)))
    pub = bus.publisher("/t")
    pub.publish(1)
    pub.publish(2)
    assert got == [("once", 1), ("other", 1), ("other", 2)]


# ---------------------------------------------------------------------------- close


def test_close_stops_delivery_to_a_queued_subscription(bus: Bus) -> None:
    sub = bus.subscribe("/t")
    pub = bus.publisher("/t")
    pub.publish("before")
    sub.close()
    pub.publish("after")
    assert sub.take() == ["before"]


def test_close_stops_delivery_to_a_callback_subscription(bus: Bus) -> None:
    got: list[Any] = []
    sub = bus.subscribe("/t", got.append)
    pub = bus.publisher("/t")
    pub.publish(1)
    sub.close()
    pub.publish(2)
    assert got == [1]


def test_close_leaves_the_other_subscribers_of_the_topic(bus: Bus) -> None:
    closing = bus.subscribe("/t")
    staying = bus.subscribe("/t")
    closing.close()
    bus.publisher("/t").publish("m")
    assert staying.take() == ["m"]
    assert closing.take() == []


def test_closing_twice_is_harmless(bus: Bus) -> None:
    sub = bus.subscribe("/t")
    other = bus.subscribe("/t")
    sub.close()
    sub.close()
    bus.publisher("/t").publish("m")
    assert other.take() == ["m"]


def test_close_does_not_forget_the_latched_message(bus: Bus) -> None:
    pub = bus.publisher("/t", latched())
    sub = bus.subscribe("/t", qos=latched())
    pub.publish("kept")
    sub.close()
    assert bus.subscribe("/t", qos=latched()).take() == ["kept"]


# ------------------------------------------------------------------ has_subscribers


def test_has_subscribers_follows_subscribe_and_close(bus: Bus) -> None:
    pub = bus.publisher("/t")
    assert not pub.has_subscribers
    a = bus.subscribe("/t")
    b = bus.subscribe("/t", lambda m: None)
    assert pub.has_subscribers
    a.close()
    assert pub.has_subscribers
    b.close()
    assert not pub.has_subscribers


def test_has_subscribers_is_per_topic(bus: Bus) -> None:
    bus.subscribe("/other")
    assert not bus.publisher("/t").has_subscribers
    assert bus.publisher("/other").has_subscribers


def test_a_tap_counts_as_a_subscriber_of_every_topic(bus: Bus) -> None:
    pub = bus.publisher("/t")
    bus.tap(lambda topic, message: None)
    assert pub.has_subscribers
    assert bus.publisher("/never/subscribed").has_subscribers


# ----------------------------------------------------------------------------- taps


def test_tap_sees_every_message_on_every_topic_with_its_topic(bus: Bus) -> None:
    seen: list[tuple[str, Any]] = []
    bus.tap(lambda topic, message: seen.append((topic, message)))
    bus.publisher("/a").publish(1)
    bus.publisher("/b", latched()).publish(2)
    assert seen == [("/a", 1), ("/b", 2)]


def test_every_tap_is_called(bus: Bus) -> None:
    first: list[Any] = []
    second: list[Any] = []
    bus.tap(lambda topic, message: first.append(message))
    bus.tap(lambda topic, message: second.append(message))
    bus.publisher("/t").publish("m")
    assert first == ["m"]
    assert second == ["m"]


def test_raising_tap_does_not_reach_the_publisher_nor_stop_other_taps(
    bus: Bus, caplog: pytest.LogCaptureFixture
) -> None:
    # A broken recorder must not turn a 500 Hz publisher (the broadcaster's update) into
    # an exception, which the controller manager would treat as a controller failure.
    seen: list[Any] = []

    def broken(topic: str, message: Any) -> None:
        raise RuntimeError("recorder bug")

    bus.tap(broken)
    bus.tap(lambda topic, message: seen.append(message))
    sub = bus.subscribe("/t")
    with caplog.at_level(logging.ERROR, logger="bar.transport.bus"):
        bus.publisher("/t").publish("m")  # must not raise
    assert seen == ["m"]
    assert sub.take() == ["m"]
    assert any(r.exc_info for r in caplog.records)


# ------------------------------------------------------------------------ threading


def test_concurrent_publishers_lose_nothing_within_depth(bus: Bus) -> None:
    per_thread, threads = 500, 4
    sub = bus.subscribe("/t", qos=reliable(per_thread * threads))
    got: list[Any] = []
    bus.subscribe("/t", got.append)
    pub = bus.publisher("/t")

    def run(k: int) -> None:
        for i in range(per_thread):
            pub.publish((k, i))

    workers = [threading.Thread(target=run, args=(k,)) for k in range(threads)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    queued = sub.take()
    assert sorted(queued) == sorted((k, i) for k in range(threads) for i in range(per_thread))
    assert sorted(got) == sorted(queued)
    assert sub.dropped == 0
    for k in range(threads):  # each publisher's own messages stay in its order
        mine = [i for (kk, i) in queued if kk == k]
        assert mine == list(range(per_thread))


# ------------------------------------------------------------- idle subscriptions


def test_has_readers_ignores_idle_subscriptions_has_subscribers_does_not(bus: Bus) -> None:
    pub = bus.publisher("/imu")
    with bus.owned_by("policy", idle=True):
        sub = bus.subscribe("/imu", qos=reliable(10))
    assert (sub.owner, sub.idle) == ("policy", True)
    assert pub.has_subscribers and not pub.has_readers
    bus.set_idle("policy", False)
    assert pub.has_readers
    bus.set_idle("policy", True)
    assert not pub.has_readers
    pub.publish(1)  # whoever publishes anyway still delivers to an idle subscription
    assert sub.take() == [1]


def test_a_waking_subscription_gets_the_providers_current_message_once(bus: Bus) -> None:
    current = [0]
    bus.provide("/imu", lambda: current[0])
    with bus.owned_by("policy", idle=True):
        sub = bus.subscribe("/imu", qos=reliable(10))
    current[0] = 7
    bus.set_idle("policy", False)
    assert sub.take() == [7]
    bus.set_idle("policy", False)  # already awake: nothing more
    assert sub.take() == []


def test_a_tap_is_a_reader(bus: Bus) -> None:
    pub = bus.publisher("/imu")
    assert not pub.has_readers
    bus.tap(lambda topic, msg: None)
    assert pub.has_readers


def test_subscriptions_outside_owned_by_or_from_another_thread_are_never_idle(bus: Bus) -> None:
    other: list[Any] = []
    with bus.owned_by("policy", idle=True):
        worker = threading.Thread(target=lambda: other.append(bus.subscribe("/imu")))
        worker.start()
        worker.join()
    plain = bus.subscribe("/imu")
    assert (other[0].owner, other[0].idle) == (None, False)
    assert (plain.owner, plain.idle) == (None, False)
    assert bus.publisher("/imu").has_readers
