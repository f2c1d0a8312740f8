"""What ``--record`` costs the control thread: bar_lite in MuJoCo, ticks with and without it.

Five ways, interleaved repeat by repeat in the same run, the same simulated seconds each:
no recording (the baseline); ``inline`` (encodes CDR, JSON and the /tf bodies in the
control thread); ``thread`` (the control thread queues copies, a writer thread in the same
interpreter encodes and writes, competing for the GIL); ``process`` (``bar run``'s and
``bar sim``'s way: the control thread copies numbers into a shared-memory ring, a writer
process encodes and writes), and ``process-generic``, the same with mcap-ros2-support's
generic CDR encoder in the writer instead of :mod:`bar.record.cdr_fast` (the way before
it). Measured: the control thread's wall time per tick, mean and p99 (``loop.tick()``
alone; the writer thread or process runs beside it as in a command). Each way twice:
free-running (as ``bar sim`` ticks) and paced at the loop's period (as ``bar run`` ticks
on the wall clock). The process ways are timed with ``full="drop"`` (``bar run``) and
their drops are printed; ``bar sim`` uses ``full="wait"``, which waits only when the ring
(4096 rows) is full. The writer process sets up (unpickles the model, builds the scene)
before the timing starts. Aim: the writer process's way costs the control thread at most
1.5× the baseline (mean tick).

For each process way also whether its writer keeps up, which decides whether a long
free-running ``bar sim --record`` ends up waiting on it once the ring is full: the rows it
had not taken when the loop stopped, how long it took to catch up, its CPU time per 100 Hz
set of messages and that CPU time over the loop's wall time per set (below 1: it can keep
up on a CPU of its own). Aim: free-running, it keeps up: CPU per set below the loop's time
per set, and no more rows behind at the end than the loop writes in two of its polls.

Before the ticks (``--parts`` picks): ``encode``, the encoding alone: the CPU time of one
100 Hz set of bar_lite's messages (the JointState, Imu, MITCommand, Twist, ControlMode and
the /tf of every moving body, taken from a running stack) written to an in-memory file,
and their CDR alone, with mcap-ros2-support's generic CDR encoder and with bar's
(:mod:`bar.record.cdr_fast`): both sides and the ratio. ``sim``, ``bar sim``'s way as a
whole: ``--sim-seconds`` (30, more than the 4096-row ring holds) free-running with
``full="wait"``, without recording and with each writer: the wall time of the ticks and
the close, and how much of it went to waiting on the writer (for a free row, and for its
backlog at the close). Aim: with bar's encoders, under :data:`SIM_AIM` of the run.

    python bench/record.py [--seconds 2] [--repeats 3] [--sim-seconds 30] [--parts encode,sim,ticks]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bar.msgs import Header, MITCommand, Twist
from bar.record import McapRecorder
from bar.record._writer_main import POLL_S
from bar.record.cdr_fast import Ros2Encoders
from bar.record.file import RecordingFile
from bar.record.frames import BodyFrames
from bar.record.recorder import RING_SLOTS
from bar.record.ros2_types import CdrEncoders
from bar.runtime import ControlLoop, build_stack
from bar.topics import CONTROL_MODE, IMU, JOINT_COMMANDS, JOINT_STATES, TF, VELOCITY_COMMAND
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/bar_lite.yaml"
AIM = 1.5
SIM_AIM = 0.05
"""The share of a free-running run that may go to waiting on the writer (its close, which
finishes the file and ends the process, takes some tens of ms in any case)."""
TICKS_PER_SET = 5
ROWS_PER_SET = 4
"""Ring rows per set: joint states, IMU, command table, bodies."""
"""bar_lite's 500 Hz ticks per 100 Hz set of recorded messages."""
PERIOD_S = 0.002
"""bar_lite's loop period: a paced tick's wall time."""
SETS = 200
GENERIC = "process-generic"
"""The process way with mcap-ros2-support's CDR encoder in the writer (as before
:mod:`bar.record.cdr_fast`): the other side of the writer's figures."""


def one_set() -> tuple[dict[str, Any], MITCommand, Any, np.ndarray, np.ndarray]:
    """The messages of one 100 Hz set from bar_lite in LOAD: the latest of each recorded
    topic, the command table, the MuJoCo model and its bodies' world poses."""
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    mm = stack.mode_manager
    assert mm.trigger("damp").success and mm.trigger("load").success
    for _ in range(250):
        loop.tick()
    latest = {topic: stack.bus.latest(topic) for topic in (JOINT_STATES.name, IMU.name,
                                                            CONTROL_MODE.name)}
    latest[VELOCITY_COMMAND.name] = Twist()
    c = stack.manager.table.commands
    command = MITCommand(Header(0.0), list(stack.loaded.robot.joint_names), c[:, 0].copy(),
                         c[:, 1].copy(), c[:, 2].copy(), c[:, 3].copy(), c[:, 4].copy())
    model, data = stack.hardware.model, stack.hardware.data  # type: ignore[attr-defined]
    loop.stop()
    return latest, command, model, data.xpos.copy(), data.xquat.copy()


def encode_cost(fast: bool, sets: int = SETS, repeats: int = 5) -> tuple[float, float]:
    """CPU seconds per 100 Hz set of bar_lite's recorded messages: (encoded and written to
    an in-memory MCAP file, JSON channels included; the CDR alone, /tf's poses included)."""
    latest, command, model, xpos, xquat = one_set()
    best = float("inf")
    for _ in range(repeats):
        file = RecordingFile(io.BytesIO(), "bench.mcap", time.time_ns(), {}, model=model,
                             scene=False, fast_cdr=fast)
        t0 = time.process_time()
        for i in range(sets):
            t = i * 0.01
            for topic, msg in latest.items():
                file.message(topic, t, msg)
            file.message(JOINT_COMMANDS.name, t, command)
            file.bodies(TF.name, t, xpos, xquat)
        best = min(best, time.process_time() - t0)
        assert not file.error, file.error
    encoders, frames = Ros2Encoders(CdrEncoders(), fast=fast), BodyFrames(model)
    pairs, messages = frames.pairs(frames.moving), list(latest.values())
    cdr = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        for i in range(sets):
            for msg in messages:
                encoders.message(msg, i)
            encoders.transforms(pairs, i, *frames.relative((xpos, xquat), frames.moving))
        cdr = min(cdr, time.process_time() - t0)
    return best / sets, cdr / sets


def _cpu_s(pid: int) -> float:
    """CPU seconds process ``pid``'s threads have run so far, from the scheduler's own
    count (``/proc/.../schedstat``, in ns): the tick-sampled ``utime`` charges a process
    that wakes every 10 ms, in step with the timer tick, with whole ticks."""
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        with contextlib.suppress(OSError):
            total += int((task / "schedstat").read_text().split()[0])
    return total * 1e-9


def tick_times(sim_seconds: float, mode: str, out: Path, paced: bool = False,
               writer: dict[str, list[float]] | None = None) -> np.ndarray:
    """Seconds per tick of the control thread, recording ``mode`` (none/inline/thread/process);
    ``paced``: one tick per loop period of wall time, as ``bar run`` ticks (free-running,
    as ``bar sim`` does, otherwise). For the process way ``writer`` gets how it kept up:
    rows behind at the end, seconds to catch up, CPU seconds per 100 Hz set."""
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    recorder = None
    if mode != "none":
        generic = mode == GENERIC
        way: Any = "process" if generic else mode
        recorder = McapRecorder(out, loop, writer=way, fast_cdr=not generic)
    mm = stack.mode_manager
    assert mm.trigger("damp").success and mm.trigger("load").success
    ticks = round(sim_seconds * stack.update_rate)
    times = np.empty(ticks)
    pid = recorder.writer_pid if recorder is not None else None
    cpu0 = 0.0
    if recorder is not None and pid is not None:  # set up (its scene built) before timing
        loop.tick()
        _caught_up(recorder)
        cpu0 = _cpu_s(pid)
    period = loop.period
    due = time.perf_counter()
    for i in range(ticks):
        t0 = time.perf_counter()
        loop.tick()
        times[i] = time.perf_counter() - t0
        if paced:
            due += period
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
    if recorder is not None:
        if pid is not None and writer is not None:
            behind = recorder.backlog
            t0 = time.perf_counter()
            _caught_up(recorder)
            writer["behind"].append(behind)
            writer["catch_up_s"].append(time.perf_counter() - t0)
            writer["cpu_per_set_s"].append((_cpu_s(pid) - cpu0) / (sim_seconds * 100.0))
        recorder.close()
        assert not recorder.error and recorder.messages > 0, recorder.error
        if recorder.dropped:
            print(f"  ({mode}: {recorder.dropped} items dropped)")
    loop.stop()
    return times


def sim_run(mode: str, sim_seconds: float, out: Path) -> tuple[float, float]:
    """``bar sim``'s way: free-running ticks, the writer process with ``full="wait"``:
    (wall seconds of the ticks and the close, seconds spent waiting on the writer: for a
    free ring row while ticking, and for the rest of its backlog at the close)."""
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    recorder = None
    if mode != "none":
        recorder = McapRecorder(out, loop, writer="process", full="wait",
                                fast_cdr=mode != GENERIC)
        loop.tick()
        _caught_up(recorder)  # set up (model, scene) before the clock starts
    mm = stack.mode_manager
    assert mm.trigger("damp").success and mm.trigger("load").success
    t0 = time.perf_counter()
    for _ in range(round(sim_seconds * stack.update_rate)):
        loop.tick()
    waited = 0.0
    if recorder is not None:
        closing = time.perf_counter()
        recorder.close()
        assert not recorder.error and not recorder.dropped, recorder.error
        waited = recorder.waited_s + time.perf_counter() - closing
    wall = time.perf_counter() - t0
    loop.stop()
    return wall, waited


def _caught_up(recorder: McapRecorder, timeout_s: float = 120.0) -> None:
    """Wait until the writer process has taken every ring row."""
    until = time.monotonic() + timeout_s
    while recorder.backlog and time.monotonic() < until:
        time.sleep(0.001)


def main() -> None:
    """Run and print both sides, the ratio, and whether the aim is met."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sim-seconds", type=float, default=30.0,
                        help="simulated seconds of the bar sim run (more than the ring holds)")
    parser.add_argument("--parts", default="encode,sim,ticks",
                        help="which parts to run, of encode, sim and ticks (default all)")
    args = parser.parse_args()
    parts = set(args.parts.split(","))
    if parts - {"encode", "sim", "ticks"}:
        parser.error(f"--parts: encode, sim or ticks, not {args.parts!r}")
    if "encode" in parts:
        print_encode_cost()
    if "sim" in parts:
        print_sim(args.sim_seconds, args.repeats)
    if "ticks" in parts:
        print_ticks(args.seconds, args.repeats)


def print_encode_cost() -> None:
    """The encoding of one set, both ways."""
    print(f"encoding one 100 Hz set of bar_lite's messages, CPU (load average "
          f"{os.getloadavg()[0]:.2f}):")
    generic, fast = encode_cost(fast=False), encode_cost(fast=True)
    for i, what in enumerate(("the set written (JSON channels and MCAP records included)",
                              "its CDR alone (JointState, Imu, Twist, String, /tf's poses)")):
        print(f"  {what}:\n    mcap-ros2-support's encoder {generic[i] * 1e6:7.1f} us, "
              f"bar.record.cdr_fast {fast[i] * 1e6:7.1f} us ({generic[i] / fast[i]:.1f}x less)")


def print_sim(sim_seconds: float, repeats: int) -> None:
    """bar sim's way, without recording and with both writers."""
    print(f"bar sim's way: {sim_seconds:g} s simulated free-running, the writer process "
          f"with full=\"wait\" (its ring holds {RING_SLOTS} rows, ~10 s), x {repeats} "
          f"(load average {os.getloadavg()[0]:.2f}):")
    walls: dict[str, list[float]] = {"none": [], GENERIC: [], "process": []}
    waits: dict[str, list[float]] = {"none": [], GENERIC: [], "process": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for mode in walls:
                wall, waited = sim_run(mode, sim_seconds, Path(tmp) / f"{r}.mcap")
                walls[mode].append(wall)
                waits[mode].append(waited)
    base = statistics.median(walls["none"])
    for mode in walls:
        wall, waited = statistics.median(walls[mode]), statistics.median(waits[mode])
        print(f"  {mode:<15}  {wall:6.2f} s ({wall / base:.2f}x none), waited on the "
              f"writer {waited:6.2f} s ({waited / wall:.0%})")
    waited = statistics.median(waits["process"]) / statistics.median(walls["process"])
    print(f"  aim: bar sim --record no longer waits on the writer (under {SIM_AIM:.0%} of the "
          f"run): {'met' if waited < SIM_AIM else 'NOT met'} ({waited:.1%})"
          f" (load average {os.getloadavg()[0]:.2f})")


def print_ticks(seconds: float, repeats: int) -> None:
    """The control thread's ticks, five ways, free-running and paced."""
    modes = ("none", "inline", "thread", GENERIC, "process")
    print(f"bar_lite, {seconds:g} s simulated x {repeats}, load average "
          f"{os.getloadavg()[0]:.2f} at the start")
    ratio = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for paced in (False, True):
            results: dict[str, list[np.ndarray]] = {mode: [] for mode in modes}
            writers: dict[str, dict[str, list[float]]] = {
                way: {"behind": [], "catch_up_s": [], "cpu_per_set_s": []}
                for way in (GENERIC, "process")}
            for r in range(repeats):
                for mode in modes:
                    results[mode].append(tick_times(seconds, mode,
                                                    Path(tmp) / f"{r}.mcap", paced,
                                                    writers.get(mode)))
            print(("paced at the loop's period, as bar run ticks" if paced else
                   "free-running, as bar sim ticks") +
                  f" (load average {os.getloadavg()[0]:.2f})")
            means = {}
            for mode, runs in results.items():
                means[mode] = statistics.median(float(t.mean()) for t in runs)
                p99 = statistics.median(float(np.percentile(t, 99)) for t in runs)
                print(f"  {mode:<15}  mean tick {means[mode] * 1e6:8.1f} us   "
                      f"p99 {p99 * 1e6:8.1f} us")
            for mode in modes[1:]:
                print(f"  {mode} / none: {means[mode] / means['none']:.2f}x")
            ratio = means["process"] / means["none"]
            print(f"  aim: the writer process's recording at most {AIM:g}x the baseline: "
                  f"{'met' if ratio <= AIM else 'NOT met'} ({ratio:.2f}x)")
            tick = PERIOD_S if paced else means["none"]  # the loop's wall time per tick
            for way, writer in writers.items():
                behind = max(writer["behind"])
                cpu = statistics.median(writer["cpu_per_set_s"])
                print(f"  {way}'s writer: {behind:.0f} of {seconds * 400:.0f} rows behind "
                      f"at the end at most, caught up in {max(writer['catch_up_s']) * 1e3:.0f} "
                      f"ms; CPU {cpu * 1e6:.0f} us per 100 Hz set (median), "
                      f"{cpu / (TICKS_PER_SET * tick):.2f}x the loop's time per set")
                if not paced and way == "process":
                    # What the loop writes in two of the writer's polls: it reads the ring
                    # every POLL_S, so up to one poll's rows wait even when it keeps up.
                    allowed = 2 * POLL_S / (TICKS_PER_SET * tick) * ROWS_PER_SET
                    met = behind <= allowed and cpu < TICKS_PER_SET * tick
                    print(f"  aim: the writer keeps up with free-running ticks (CPU per set "
                          f"below the loop's time per set, at most {allowed:.0f} rows, two "
                          f"polls' worth, behind): {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
