"""Benchmark: the mode manager on the bar_lite stack (mock hardware, simulated clock).

Measures, with ``time.perf_counter_ns`` and medians over repeats (garbage collector off
while timing, as ``timeit`` does):

(a) one mode-manager tick with no input: ``mode_manager.tick(t)`` with ``t`` advancing past
    the tick period on every call, so every call does the 50 Hz work (poll /joy, poll
    queued triggers, publish /control_mode), with and without a /control_mode
    subscriber; and a call that is not due yet (what the other 9 of 10 control ticks cost);
(b) one intent that switches controllers: ``trigger("load")`` from damping (damping →
    standby) and ``trigger("damp")`` back (standby → damping), each timed on its own,
    against the bare ``ControllerManager.switch_controller`` calls that do the same switches
    and against ``ModeChart.send`` alone (the statechart with a switch that always agrees);
(c) a full control tick with everything (``ControlLoop.tick``: read, safety, mode manager,
    controllers, limits, write, mock physics) against a bare ``ControllerManager.update``;
(d) the latency from a safety fault appearing in the hardware state (a joint's measured
    position set past its limit and margin, between two ticks) to the damping controller
    writing commands (stiffness column all 0 and damping column equal to the damping
    controller's parameters in the commands the mock hardware received), in control ticks,
    over 100 trials from standby, the fault landing at every phase of the 50 Hz mode-manager
    tick. Target: at most 2 ticks.

Run from the repository root:  python bench/modes.py
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from bar.control import DAMPING, STIFFNESS, Strictness
from bar.hardware import MockHardware, MockHardwareSpec
from bar.modes.machine import AcceptingSwitcher, ModeChart
from bar.runtime import ControlLoop, Stack, build_stack
from bar.topics import CONTROL_MODE
from bar.transport import reliable
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/bar_lite.yaml"
TARGET_TICKS = 2


def bring_up() -> tuple[Stack, ControlLoop, MockHardware]:
    report = validate_path(CONFIG)
    if report.loaded is None or report.chart is None:
        raise SystemExit(f"bench: {CONFIG} is not valid: {[str(p) for p in report.problems]}")
    robot = report.loaded.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    stack = build_stack(report.loaded, hardware=hw, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    return stack, loop, hw


def mode_controllers(stack: Stack) -> list[str]:
    cm = stack.manager
    return [c for c in cm.active_controllers() if cm.holds_commands(c)]


def must(result: object, what: str) -> None:
    if not getattr(result, "success", getattr(result, "ok", False)):
        raise SystemExit(f"bench: {what}: {getattr(result, 'message', result)}")


# ------------------------------------------------------------------------------ timing
def per_call_ns(fn: Callable[[], object], iterations: int) -> float:
    start = time.perf_counter_ns()
    for _ in range(iterations):
        fn()
    return (time.perf_counter_ns() - start) / iterations


def median_per_call_us(fn: Callable[[], object], iterations: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean µs per call of ``iterations`` calls."""
    per_call_ns(fn, max(50, iterations // 10))  # warm-up
    runs: list[float] = []
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            runs.append(per_call_ns(fn, iterations))
    finally:
        if gc_was_enabled:
            gc.enable()
    return statistics.median(runs) / 1e3


def median_each_us(fn: Callable[[], object], samples: int) -> float:
    """Median µs of ``samples`` single calls, each timed on its own."""
    out: list[int] = []
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(samples):
            start = time.perf_counter_ns()
            fn()
            out.append(time.perf_counter_ns() - start)
    finally:
        if gc_was_enabled:
            gc.enable()
    return statistics.median(out) / 1e3


# ------------------------------------------------------------------------- (a) tick
def bench_mode_manager_tick(iterations: int, repeats: int) -> dict[str, float]:
    stack, loop, _ = bring_up()
    mm = stack.mode_manager
    period = 1.0 / mm.params.tick_rate_hz
    clock = [stack.clock.now() + 1.0]

    def due() -> None:
        clock[0] += period * 1.0001  # always past the period: every call does the work
        mm.tick(clock[0])

    def not_due() -> None:
        mm.tick(clock[0])  # same time again: before the next tick is due

    out = {"due, no subscriber": median_per_call_us(due, iterations, repeats)}
    sub = stack.bus.subscribe(CONTROL_MODE.name, qos=reliable(1))
    before = len(mm.transitions)
    counted = [0]
    stack.bus.tap(lambda topic, _msg: counted.__setitem__(0, counted[0] + (
        topic == CONTROL_MODE.name)))
    out["due, /control_mode subscribed"] = median_per_call_us(due, iterations, repeats)
    calls = max(50, iterations // 10) + iterations * repeats
    if counted[0] != calls or len(mm.transitions) != before:
        raise SystemExit(f"bench: {counted[0]} /control_mode messages for {calls} ticks")
    sub.close()
    out["not due (9 of 10 control ticks)"] = median_per_call_us(not_due, iterations, repeats)
    if mode_controllers(stack) != ["zero_torque_controller"]:
        raise SystemExit("bench: a tick with no input changed the controllers")
    loop.stop()
    return out


# ----------------------------------------------------------------------- (b) intent
def bench_intents(samples: int) -> dict[str, float]:
    stack, loop, _ = bring_up()
    mm, cm = stack.mode_manager, stack.manager
    must(mm.trigger("damp"), "damp")
    loop.tick()

    def load() -> None:
        mm.trigger("load")

    def damp() -> None:
        mm.trigger("damp")

    load_us: list[float] = []
    damp_us: list[float] = []
    for _ in range(20):  # warm-up
        load()
        damp()
    for _ in range(samples):
        load_us.append(median_each_us(load, 1))
        if mm.state != "standby":
            raise SystemExit(f"bench: load left the chart in {mm.state}")
        damp_us.append(median_each_us(damp, 1))
        if mm.state != "damping":
            raise SystemExit(f"bench: damp left the chart in {mm.state}")
    out = {
        "load (damping → standby)": statistics.median(load_us),
        "damp (standby → damping)": statistics.median(damp_us),
    }

    def bare_load() -> None:
        cm.switch_controller(activate=["standby_controller"],
                             deactivate=["damping_controller"], strictness=Strictness.STRICT)

    def bare_damp() -> None:
        cm.switch_controller(activate=["damping_controller"],
                             deactivate=["standby_controller"], strictness=Strictness.STRICT)

    bare_load_us: list[float] = []
    bare_damp_us: list[float] = []
    for _ in range(samples):
        bare_load_us.append(median_each_us(bare_load, 1))
        bare_damp_us.append(median_each_us(bare_damp, 1))
    if mode_controllers(stack) != ["damping_controller"]:
        raise SystemExit(f"bench: bare switches ended in {mode_controllers(stack)}")
    out["bare switch_controller damping → standby"] = statistics.median(bare_load_us)
    out["bare switch_controller standby → damping"] = statistics.median(bare_damp_us)

    # The statechart alone: the same chart, a switch that always agrees at once.
    chart = ModeChart(stack.chart, AcceptingSwitcher())
    chart.set_guards(safety_ok=True)
    chart.send("damp")
    chart_us: list[float] = []
    for _ in range(samples):
        chart_us.append(median_each_us(lambda: chart.send("load"), 1))
        chart_us.append(median_each_us(lambda: chart.send("damp"), 1))
    if chart.state != "damping":
        raise SystemExit(f"bench: the bare chart ended in {chart.state}")
    out["ModeChart.send alone (no-op switch)"] = statistics.median(chart_us)
    loop.stop()
    return out


# ------------------------------------------------------------------ (c) control tick
def bare_update(stack: Stack, start: float, period: float) -> Callable[[], None]:
    """``ControllerManager.update`` alone, time advancing one period per call."""
    t = [start]
    update = stack.manager.update

    def bare() -> None:
        update(t[0], period)
        t[0] += period

    return bare


def bench_control_tick(iterations: int, repeats: int) -> dict[str, tuple[float, float]]:
    stack, loop, _ = bring_up()
    mm = stack.mode_manager
    period = loop.period
    out: dict[str, tuple[float, float]] = {}
    for state, intent in (("damping", "damp"), ("standby", "load")):
        must(mm.trigger(intent), intent)
        if mm.state != state:
            raise SystemExit(f"bench: expected {state}, chart in {mm.state}")
        full = median_per_call_us(loop.tick, iterations, repeats)
        bare = bare_update(stack, stack.clock.now(), period)
        out[state] = (full, median_per_call_us(bare, iterations, repeats))
        if mm.state != state or loop.mode_manager_failure or not stack.safety.status.ok:
            raise SystemExit(f"bench: the stack left {state} while timing ({mm.state})")
    loop.stop()
    return out


def bench_tick_parts(ticks: int) -> dict[str, float]:
    """Where a ControlLoop.tick goes (damping active): µs per tick of each part.

    Each part is wrapped in a timer on its instance, so the parts add a little overhead;
    "loop itself" is the wrapped tick minus the parts.
    """
    stack, loop, hw = bring_up()
    mm = stack.mode_manager
    must(mm.trigger("damp"), "damp")
    parts: dict[str, int] = {}

    def timed(name: str, obj: object, attr: str) -> None:
        fn = getattr(obj, attr)
        parts[name] = 0

        def wrapper(*args: object) -> object:
            start = time.perf_counter_ns()
            try:
                return fn(*args)
            finally:
                parts[name] += time.perf_counter_ns() - start

        setattr(obj, attr, wrapper)

    timed("hardware.read (mock)", hw, "read")
    timed("manager.read (state copy)", stack.manager, "read")
    timed("safety.check", stack.safety, "check")
    timed("mode manager on_safety", mm, "on_safety")
    timed("mode manager tick (due 1 in 10)", mm, "tick")
    timed("manager.update", stack.manager, "update")
    timed("hardware.write (mock)", hw, "write")
    timed("hardware.step (mock physics)", hw, "step")
    for _ in range(200):
        loop.tick()
    for name in parts:
        parts[name] = 0
    gc.disable()
    start = time.perf_counter_ns()
    for _ in range(ticks):
        loop.tick()
    total = time.perf_counter_ns() - start
    gc.enable()
    out = {name: ns / ticks / 1e3 for name, ns in parts.items()}
    out["loop itself (IMU, hooks, clock)"] = (total - sum(parts.values())) / ticks / 1e3
    out["total (with the timers)"] = total / ticks / 1e3
    loop.stop()
    return out


# --------------------------------------------------------------------- (d) latency
def bench_fault_latency(trials: int) -> tuple[list[int], list[float]]:
    stack, loop, hw = bring_up()
    mm = stack.mode_manager
    damping = np.asarray(stack.loaded.params["damping_controller"].damping, dtype=float)
    limits = stack.loaded.robot.joint_limits()
    margin = stack.loaded.config.safety.position_margin
    sent = hw.commands

    def damping_written() -> bool:
        return bool((sent[:, STIFFNESS] == 0.0).all() and np.array_equal(
            sent[:, DAMPING], damping))

    must(mm.trigger("damp"), "damp")
    latencies: list[int] = []
    fault_tick_us: list[float] = []
    ticks_per_mm = round(stack.update_rate / mm.params.tick_rate_hz)
    for trial in range(trials):
        must(mm.trigger("load"), f"trial {trial}: load")
        for _ in range(5 + trial % ticks_per_mm):  # the fault lands at every 50 Hz phase
            loop.tick()
        if mm.state != "standby" or damping_written():
            raise SystemExit(f"bench: trial {trial} did not start from standby")
        joint = trial % len(limits)
        hw.q[joint] = limits[joint].position_max + margin + 0.2
        n = 0
        while n < 50:
            start = time.perf_counter_ns()
            loop.tick()
            if n == 0:
                fault_tick_us.append((time.perf_counter_ns() - start) / 1e3)
            n += 1
            if damping_written():
                break
        else:
            raise SystemExit(f"bench: trial {trial}: damping never wrote commands")
        latencies.append(n)
        hw.q[joint] = 0.0
        hw.dq[:] = 0.0
        for _ in range(1000):
            loop.tick()
            if stack.safety.status.ok:
                break
        loop.tick()  # the mode manager sees safety ok before the next load
    if loop.mode_manager_failure:
        raise SystemExit(f"bench: mode manager failed: {loop.mode_manager_failure}")
    loop.stop()
    return latencies, fault_tick_us


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2000, help="calls per repeat")
    parser.add_argument("--repeats", type=int, default=9, help="repeats (median reported)")
    parser.add_argument("--samples", type=int, default=500, help="intent pairs timed")
    parser.add_argument("--trials", type=int, default=100, help="safety-fault trials")
    args = parser.parse_args(argv)
    if min(args.iterations, args.repeats, args.samples, args.trials) < 1:
        parser.error("--iterations, --repeats, --samples and --trials must be >= 1")

    print("bench/modes.py: the mode manager on bar_lite (23 joints, mock hardware, 500 Hz)")
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}, {os.cpu_count()} CPUs")

    print(f"\n(a) one mode-manager tick with no input "
          f"(median of {args.repeats} x {args.iterations} calls)")
    ticks = bench_mode_manager_tick(args.iterations, args.repeats)
    for what, us in ticks.items():
        print(f"    {what:<40} {us:8.2f} µs")

    print(f"\n(b) one intent that switches controllers (median of {args.samples} each)")
    intents = bench_intents(args.samples)
    for what, us in intents.items():
        print(f"    {what:<40} {us:8.1f} µs")
    ratio_load = intents["load (damping → standby)"] / intents[
        "bare switch_controller damping → standby"]
    ratio_damp = intents["damp (standby → damping)"] / intents[
        "bare switch_controller standby → damping"]
    print(f"    intent / bare switch: load {ratio_load:.1f}x, damp {ratio_damp:.1f}x")

    print(f"\n(c) one control tick (median of {args.repeats} x {args.iterations} ticks)")
    print(f"    {'state':<10} {'ControlLoop.tick µs':>20} {'manager.update µs':>18} "
          f"{'ratio':>6}")
    for state, (full, bare) in bench_control_tick(args.iterations, args.repeats).items():
        print(f"    {state:<10} {full:>20.2f} {bare:>18.2f} {full / bare:>5.2f}x")

    print(f"    where the damping tick goes ({args.iterations * args.repeats} ticks):")
    for what, us in bench_tick_parts(args.iterations * args.repeats).items():
        print(f"      {what:<40} {us:7.2f} µs")

    print(f"\n(d) safety fault in hardware state → damping writing commands "
          f"({args.trials} trials from standby)")
    latencies, fault_us = bench_fault_latency(args.trials)
    counts = {n: latencies.count(n) for n in sorted(set(latencies))}
    print(f"    latency in control ticks: min {min(latencies)}, "
          f"median {statistics.median(latencies):g}, max {max(latencies)}; "
          f"histogram {counts}")
    print(f"    the tick that handles the fault: median {statistics.median(fault_us):.1f} µs, "
          f"max {max(fault_us):.1f} µs")
    verdict = "met" if max(latencies) <= TARGET_TICKS else "NOT met"
    print(f"    target ≤ {TARGET_TICKS} ticks: {verdict} (worst {max(latencies)})")
    return 0 if max(latencies) <= TARGET_TICKS else 1


if __name__ == "__main__":
    sys.exit(main())
