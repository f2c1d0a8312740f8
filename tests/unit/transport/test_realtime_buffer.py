"""RealtimeBuffer: the control loop reads the newest complete value and never blocks.

"Never blocks" is shown without timing anything: another thread holds the buffer's lock
and waits for an event that this thread sets only after ``read()`` has returned. A blocking
``read()`` would wait out the helper's (generous) safety timeout, by which time the lock is
free again, so the ``lock still held`` assertion would fail.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from bar.transport import RealtimeBuffer

SAFETY_TIMEOUT_S = 30.0
"""Only so a broken buffer fails the test instead of hanging it; never asserted on."""


@contextmanager
def lock_held_by_another_thread(buf: RealtimeBuffer[object]) -> Iterator[threading.Thread]:
    """Hold ``buf``'s lock from a second thread for the duration of the block."""
    held = threading.Event()
    release = threading.Event()

    def hold() -> None:
        with buf._lock:
            held.set()
            release.wait(SAFETY_TIMEOUT_S)

    holder = threading.Thread(target=hold, daemon=True)
    holder.start()
    assert held.wait(SAFETY_TIMEOUT_S)
    try:
        yield holder
    finally:
        release.set()
        holder.join(SAFETY_TIMEOUT_S)


def test_empty_buffer_reads_none() -> None:
    assert RealtimeBuffer().read() is None


def test_initial_value_is_read_before_any_write() -> None:
    buf: RealtimeBuffer[str] = RealtimeBuffer("initial")
    assert buf.read() == "initial"
    assert buf.writes == 0


def test_newest_value_wins() -> None:
    buf: RealtimeBuffer[int] = RealtimeBuffer()
    for i in range(5):
        buf.write(i)
    assert buf.read() == 4
    assert buf.read() == 4  # reading does not consume
    assert buf.writes == 5


def test_clear_empties_the_slot() -> None:
    buf: RealtimeBuffer[str] = RealtimeBuffer("initial")
    buf.write("x")
    buf.read()
    buf.clear()
    assert buf.read() is None


def test_read_returns_the_previous_value_at_once_while_another_thread_holds_the_lock() -> None:
    buf: RealtimeBuffer[object] = RealtimeBuffer()
    buf.write("old")
    assert buf.read() == "old"
    with lock_held_by_another_thread(buf):
        buf._value = "half-written"  # what a writer inside the lock has not finished yet
        value = buf.read()
        still_held = buf._lock.locked()
    assert value == "old"
    assert still_held, "read() returned only after the writer let go: it blocked"
    assert buf.read() == "half-written"  # once the lock is free, the newest value


def test_a_writer_waits_for_the_lock_but_the_reader_does_not() -> None:
    buf: RealtimeBuffer[object] = RealtimeBuffer()
    buf.write("old")
    buf.read()
    with lock_held_by_another_thread(buf):
        writer = threading.Thread(target=buf.write, args=("new",), daemon=True)
        writer.start()
        reads = [buf.read() for _ in range(100)]
        writer_waiting = writer.is_alive()
        still_held = buf._lock.locked()
    writer.join(SAFETY_TIMEOUT_S)
    assert reads == ["old"] * 100
    assert still_held
    assert writer_waiting, "the writer finished while another thread held the lock"
    assert buf.read() == "new"
    assert buf.writes == 2


def test_read_under_contention_gives_the_value_read_last_time_not_an_unseen_write() -> None:
    # The reader falls back to what *it* saw last, even if writes happened in between.
    buf: RealtimeBuffer[object] = RealtimeBuffer()
    buf.write("seen")
    assert buf.read() == "seen"
    buf.write("written but never read")
    with lock_held_by_another_thread(buf):
        value = buf.read()
    assert value == "seen"
    assert buf.read() == "written but never read"


def test_concurrent_writer_and_reader_never_see_a_torn_or_older_value() -> None:
    n = 20_000
    buf: RealtimeBuffer[tuple[int, int]] = RealtimeBuffer((-1, -1))
    start = threading.Event()

    def write_all() -> None:
        start.wait(SAFETY_TIMEOUT_S)
        for i in range(n):
            buf.write((i, i))

    writer = threading.Thread(target=write_all, daemon=True)
    writer.start()
    start.set()
    seen: list[tuple[int, int]] = []
    while writer.is_alive():
        seen.append(buf.read())  # type: ignore[arg-type]
    writer.join(SAFETY_TIMEOUT_S)
    seen.append(buf.read())  # type: ignore[arg-type]

    assert all(isinstance(v, tuple) and len(v) == 2 and v[0] == v[1] for v in seen)
    firsts = [v[0] for v in seen]
    assert firsts == sorted(firsts), "the reader went back to an older value"
    assert all(-1 <= i < n for i in firsts)
    assert seen[-1] == (n - 1, n - 1)
    assert buf.writes == n
