"""The recorder's writer process: it writes what the inline way writes, exits on close, and
neither a full ring nor a killed writer ever holds the control loop up.

Real MuJoCo (bar_lite), a real child process, real signals; every wait is on an event.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

import pytest
from mcap.reader import make_reader

from bar.record import McapRecorder, read_recording
from bar.runtime import ControlLoop, build_stack
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
RING_TOPICS = {"/lite/joint_states", "/imu/data", "/lite/joint_commands", "/tf", "/tf_static"}


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state == "Z"


@pytest.fixture
def loop() -> Iterator[ControlLoop]:
    report = validate_path(ROOT / "configs/bar_lite.yaml")
    assert report.loaded is not None and report.chart is not None, report.problems
    loop = ControlLoop(build_stack(report.loaded, chart=report.chart))
    loop.start()
    assert loop.stack.mode_manager.trigger("damp").success
    yield loop
    loop.stop()


def _counts(path: Path) -> dict[str, int]:
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    return {summary.channels[c].topic: n
            for c, n in summary.statistics.channel_message_counts.items()}


def test_the_writer_process_writes_what_the_inline_way_writes_and_ends_on_close(
        loop: ControlLoop, tmp_path: Path) -> None:
    inline = McapRecorder(tmp_path / "inline.mcap", loop, writer="inline")
    process = McapRecorder(tmp_path / "process.mcap", loop, writer="process")
    pid = process.writer_pid
    assert pid is not None and not _gone(pid)
    for _ in range(100):
        loop.tick()
    inline.close()
    process.close()
    assert not process.error and not process.dropped
    assert _gone(pid)  # reaped by close: no orphan, no zombie
    assert process.counts == inline.counts and process.messages == inline.messages
    assert _counts(tmp_path / "process.mcap") == _counts(tmp_path / "inline.mcap")
    got = read_recording(tmp_path / "process.mcap")
    want = read_recording(tmp_path / "inline.mcap")
    for topic in (*RING_TOPICS, "/control_mode", "/safety_status"):
        assert _unstamped(got[topic]) == _unstamped(want[topic]), topic


def _unstamped(value: Any) -> Any:
    """Stack times and contents; the headers' epoch stamps differ (two recorders)."""
    if isinstance(value, dict):
        return {k: _unstamped(v) for k, v in value.items() if k != "header"}
    if isinstance(value, list | tuple):
        return [_unstamped(v) for v in value]
    return value


def test_a_full_ring_drops_and_counts_and_the_loop_never_waits(
        loop: ControlLoop, tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    recorder = McapRecorder(path, loop, writer="process", ring_slots=4)
    pid = recorder.writer_pid
    assert pid is not None
    os.kill(pid, signal.SIGSTOP)  # the writer reads nothing until it is continued
    try:
        assert recorder.rows == 0
        for _ in range(50):  # 100 ms of bar_lite: ~10 of each ring record, 4 slots
            loop.tick()
        assert recorder.rows == 4 and recorder.dropped > 0
        dropped = recorder.dropped
    finally:
        os.kill(pid, signal.SIGCONT)
    recorder.close()
    assert not recorder.error and recorder.dropped == dropped
    assert sum(n for topic, n in recorder.counts.items() if topic in RING_TOPICS) == 4
    assert _gone(pid)


def test_with_full_wait_a_full_ring_holds_the_loop_until_the_writer_takes_a_row_and_counts_it(
        loop: ControlLoop, tmp_path: Path) -> None:
    recorder = McapRecorder(tmp_path / "run.mcap", loop, writer="process", ring_slots=4,
                            full="wait")
    pid = recorder.writer_pid
    assert pid is not None
    os.kill(pid, signal.SIGSTOP)  # the writer reads nothing until it is continued
    ticking = threading.Thread(target=lambda: [loop.tick() for _ in range(50)])
    try:
        ticking.start()
        deadline = time.monotonic() + 60.0
        while recorder.rows < 4 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert recorder.rows == 4 and ticking.is_alive()  # held at the fifth row
    finally:
        os.kill(pid, signal.SIGCONT)
    ticking.join(timeout=120.0)
    assert not ticking.is_alive()
    recorder.close()
    assert not recorder.error and recorder.dropped == 0 and recorder.waited_s > 0.0
    assert sum(n for topic, n in recorder.counts.items() if topic in RING_TOPICS) == \
        recorder.rows > 4


@pytest.mark.parametrize("full", ["drop", "wait"])  # bar run's and bar sim's
def test_a_killed_writer_is_reported_and_the_loop_goes_on(loop: ControlLoop, tmp_path: Path,
                                                         full: Literal["drop", "wait"]) -> None:
    recorder = McapRecorder(tmp_path / "run.mcap", loop, writer="process", ring_slots=64,
                            full=full)
    pid = recorder.writer_pid
    assert pid is not None
    for _ in range(10):
        loop.tick()
    os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 60.0
    while not recorder.error and time.monotonic() < deadline:
        loop.tick()  # it notices between ticks, never in one
    assert "its writer process was killed by SIGKILL" in recorder.error
    rows, ticks = recorder.rows, loop.ticks
    for _ in range(20):
        loop.tick()
    assert loop.ticks == ticks + 20 and recorder.rows == rows  # recording stopped, loop not
    recorder.close()
    assert "killed by SIGKILL" in recorder.error and str(tmp_path / "run.mcap") in recorder.error
    assert _gone(pid)


def test_without_a_model_the_imu_frame_goes_on_tf_from_the_writer_process_too(
        tmp_path: Path) -> None:
    report = validate_path(ROOT / "tests/fixtures/configs/bar_lite_ros2.yaml")  # mock joints
    assert report.loaded is not None and report.chart is not None, report.problems
    loop = ControlLoop(build_stack(report.loaded, chart=report.chart))
    loop.start()
    try:
        inline = McapRecorder(tmp_path / "inline.mcap", loop, writer="inline")
        process = McapRecorder(tmp_path / "process.mcap", loop, writer="process")
        for _ in range(30):
            loop.tick()
            loop.stack.clock.advance(loop.period)  # type: ignore[attr-defined]
        inline.close()
        process.close()
    finally:
        loop.stop()
    assert not process.error and process.counts == inline.counts
    assert process.counts["/tf"] > 1 and process.counts["/imu/data"] > 1
    got = read_recording(tmp_path / "process.mcap")
    assert got["/tf"][0][1]["transforms"][0]["child_frame_id"] == "imu_link"
    assert _unstamped(got["/tf"]) == _unstamped(read_recording(tmp_path / "inline.mcap")["/tf"])
