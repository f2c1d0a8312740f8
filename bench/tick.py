"""Benchmark: one full control tick of bar against a hand-written numpy loop.

The bar tick is what ``ControlLoop.tick`` does minus physics (``MockHardware.step`` is not
called) and minus the hooks: ``hardware.read`` and ``ControllerManager.read`` (the copy of
q, dq, tau into the state table), ``ControllerManager.update`` (the active mode controller plus the
joint_state_broadcaster, which has no subscribers; unclaimed interfaces; the command clamp)
and ``hardware.write``. Two mode controllers are measured: standby_controller while it
interpolates its first segment (so its gains ramp every tick) and damping_controller.

The baseline is the same arithmetic on preallocated arrays in one plain function: copy the
measured state in, interpolate and ramp the gains (or copy the held damping row), check the
commands are finite, clip them to the same bounds, copy them out. Both are measured in the
same run, interleaved repeat by repeat, and the bench checks that both produce the same
commands. Aim: bar at most 3x the baseline.

Run from the repository root:  python bench/tick.py   (or: make bench)
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bar.control import (
    DAMPING,
    EFFORT,
    POSITION,
    STIFFNESS,
    VELOCITY,
    ControllerManager,
    JointLimits,
    ReturnType,
)
from bar.controllers import StandbyController, default_registry
from bar.hardware.mock import MockHardware, MockHardwareSpec
from bar.transport import Bus

JOINT_COUNTS = (12, 23, 48)
UPDATE_RATE = 500.0
PERIOD = 1.0 / UPDATE_RATE
FIRST_SEGMENT = 3600.0
"""Seconds: long enough that every measured tick is inside standby's first segment."""
AIM = 3.0

Array = NDArray[np.float64]


# ------------------------------------------------------------------------------ the robot
@dataclass(slots=True)
class Robot:
    """A programmatically built robot: limits, hardware, manager and the parameters used."""

    limits: list[JointLimits]
    hardware: MockHardware
    manager: ControllerManager
    clock: list[float]
    start_position: Array
    pose_0: Array
    target_stiffness: Array
    target_damping: Array
    damping: Array


def build_robot(n: int) -> Robot:
    """n joints, every controller of a mode switch loaded with params sized to n."""
    rng = np.random.default_rng(n)
    names = [f"joint_{i:02d}" for i in range(n)]
    limits = [
        JointLimits(
            name=name,
            position_min=-2.5,
            position_max=2.5,
            velocity_max=30.0,
            effort_max=88.0,
            stiffness_max=300.0,
            damping_max=20.0,
        )
        for name in names
    ]
    start = rng.uniform(-1.0, 1.0, n)
    pose_0 = rng.uniform(-1.0, 1.0, n)
    pose_1 = rng.uniform(-1.0, 1.0, n)
    kp = rng.uniform(15.0, 150.0, n)
    kd = rng.uniform(0.5, 5.0, n)
    damping = rng.uniform(0.5, 3.0, n)

    hardware = MockHardware(
        MockHardwareSpec(initial_position=start.tolist()), names, [lim.effort_max for lim in limits]
    )
    hardware.dq[:] = rng.uniform(-0.5, 0.5, n)
    hardware.tau[:] = rng.uniform(-5.0, 5.0, n)
    clock = [0.0]
    manager = ControllerManager(limits, UPDATE_RATE, Bus(), lambda: clock[0], default_registry())
    manager.load_controller("joint_state_broadcaster", "bar/JointStateBroadcaster", {})
    manager.load_controller("zero_torque_controller", "bar/ZeroTorqueController", {"joints": names})
    manager.load_controller(
        "damping_controller",
        "bar/DampingController",
        {"joints": names, "damping": damping.tolist()},
        fallback_controllers=["zero_torque_controller"],
    )
    manager.load_controller(
        "standby_controller",
        "bar/StandbyController",
        {
            "joints": names,
            "target_stiffness": kp.tolist(),
            "target_damping": kd.tolist(),
            "segment_durations": [FIRST_SEGMENT, 2.0],
            "pose_segment_0": pose_0.tolist(),
            "pose_segment_1": pose_1.tolist(),
        },
        fallback_controllers=["damping_controller"],
    )
    for name in ("joint_state_broadcaster", "zero_torque_controller", "damping_controller",
                 "standby_controller"):
        if manager.configure_controller(name) is not ReturnType.OK:
            raise SystemExit(f"bench: could not configure {name}")
    robot = Robot(limits, hardware, manager, clock, start, pose_0, kp, kd, damping)
    read_state(robot)  # so activation captures the measured position
    switch(robot, ["joint_state_broadcaster", "zero_torque_controller"], [])
    return robot


def read_state(robot: Robot) -> None:
    robot.hardware.read(robot.clock[0])
    robot.manager.read(robot.hardware.state)


def switch(robot: Robot, activate: Sequence[str], deactivate: Sequence[str]) -> None:
    result = robot.manager.switch_controller(activate=activate, deactivate=deactivate)
    if not result.ok:
        raise SystemExit(f"bench: {result.message}")


def bar_tick(robot: Robot) -> Callable[[], None]:
    """One tick as ControlLoop.tick does it, without physics; time advances one period."""
    hw = robot.hardware
    s = hw.state
    manager = robot.manager
    commands = manager.table.commands
    clock = robot.clock

    def tick() -> None:
        t = clock[0]
        hw.read(t)
        manager.read(s)
        manager.update(t, PERIOD)
        hw.write(commands, t)
        clock[0] = t + PERIOD

    return tick


# ------------------------------------------------------------------------------ baseline
@dataclass(slots=True)
class Baseline:
    """Preallocated arrays and the hand-written ticks."""

    q: Array
    dq: Array
    tau: Array
    lower: Array
    upper: Array
    start: Array
    pose_0: Array
    kp: Array
    kd: Array
    held: Array
    state: Array
    cmd: Array
    out: Array
    scratch: Array
    t: float = 0.0
    t0: float = 0.0
    finite: bool = True

    @classmethod
    def for_robot(cls, robot: Robot) -> Baseline:
        n = len(robot.limits)
        lim = robot.manager.limiter
        held = np.zeros((n, 5))
        held[:, POSITION] = robot.start_position
        held[:, DAMPING] = robot.damping
        hw = robot.hardware
        return cls(
            q=hw.q.copy(), dq=hw.dq.copy(), tau=hw.tau.copy(),
            lower=lim.lower.copy(), upper=lim.upper.copy(),
            start=robot.start_position.copy(), pose_0=robot.pose_0.copy(),
            kp=robot.target_stiffness.copy(), kd=robot.target_damping.copy(), held=held,
            state=np.zeros((n, 3)), cmd=np.zeros((n, 5)), out=np.zeros((n, 5)),
            scratch=np.zeros(n),
        )

    def standby_tick(self) -> None:
        state, cmd, scratch = self.state, self.cmd, self.scratch
        t = self.t
        state[:, POSITION] = self.q
        state[:, VELOCITY] = self.dq
        state[:, EFFORT] = self.tau
        elapsed = t - self.t0
        alpha = elapsed / FIRST_SEGMENT
        np.subtract(self.pose_0, self.start, out=scratch)
        scratch *= alpha
        scratch += self.start
        cmd.fill(0.0)
        cmd[:, POSITION] = scratch
        ramp = min(1.0, elapsed / FIRST_SEGMENT)
        np.multiply(self.kp, ramp, out=cmd[:, STIFFNESS])
        np.multiply(self.kd, ramp, out=cmd[:, DAMPING])
        self.finite = math.isfinite(float(cmd.sum()))
        np.clip(cmd, self.lower, self.upper, out=cmd)
        np.copyto(self.out, cmd)
        self.t = t + PERIOD

    def damping_tick(self) -> None:
        state, cmd = self.state, self.cmd
        state[:, POSITION] = self.q
        state[:, VELOCITY] = self.dq
        state[:, EFFORT] = self.tau
        np.copyto(cmd, self.held)
        self.finite = math.isfinite(float(cmd.sum()))
        np.clip(cmd, self.lower, self.upper, out=cmd)
        np.copyto(self.out, cmd)
        self.t += PERIOD


# ------------------------------------------------------------------------------ timing
def time_per_call_ns(fn: Callable[[], None], iterations: int) -> float:
    start = time.perf_counter_ns()
    for _ in range(iterations):
        fn()
    return (time.perf_counter_ns() - start) / iterations


def compare(
    bar: Callable[[], None], base: Callable[[], None], iterations: int, repeats: int
) -> tuple[float, float]:
    """Median ns per call of each, repeats interleaved so noise hits both alike."""
    for fn in (bar, base):
        time_per_call_ns(fn, max(200, iterations // 10))  # warm-up
    bar_ns: list[float] = []
    base_ns: list[float] = []
    gc_was_enabled = gc.isenabled()
    gc.disable()  # as timeit does
    try:
        for _ in range(repeats):
            bar_ns.append(time_per_call_ns(bar, iterations))
            base_ns.append(time_per_call_ns(base, iterations))
    finally:
        if gc_was_enabled:
            gc.enable()
    return statistics.median(bar_ns), statistics.median(base_ns)


@dataclass(slots=True)
class Row:
    controller: str
    joints: int
    bar_us: float
    base_us: float

    @property
    def ratio(self) -> float:
        return self.bar_us / self.base_us


def check_same(robot: Robot, base: Baseline, what: str) -> None:
    """Both produced the same commands for the same state and time."""
    if not np.allclose(robot.hardware.commands, base.out, rtol=1e-12, atol=1e-12):
        worst = float(np.max(np.abs(robot.hardware.commands - base.out)))
        raise SystemExit(f"bench: {what}: bar and the baseline disagree (max diff {worst:g})")


def bench_joints(n: int, iterations: int, repeats: int) -> list[Row]:
    robot = build_robot(n)
    tick = bar_tick(robot)
    base = Baseline.for_robot(robot)
    rows: list[Row] = []

    # standby_controller, interpolating its first segment with the gains ramping.
    switch(robot, ["standby_controller"], ["zero_torque_controller"])
    base.t0 = base.t = robot.clock[0]  # standby starts its time at its first update
    tick()
    base.standby_tick()
    check_same(robot, base, f"standby, {n} joints")
    bar_ns, base_ns = compare(tick, base.standby_tick, iterations, repeats)
    standby = robot.manager.controller("standby_controller")
    assert isinstance(standby, StandbyController)
    if standby.segment != 0 or standby.is_finished:
        raise SystemExit("bench: standby left its first segment; raise FIRST_SEGMENT")
    base.t = robot.clock[0]
    tick()
    base.standby_tick()
    check_same(robot, base, f"standby, {n} joints, after timing")
    rows.append(Row("standby", n, bar_ns / 1e3, base_ns / 1e3))

    # damping_controller, holding the position captured at activation.
    switch(robot, ["damping_controller"], ["standby_controller"])
    tick()
    base.damping_tick()
    check_same(robot, base, f"damping, {n} joints")
    bar_ns, base_ns = compare(tick, base.damping_tick, iterations, repeats)
    rows.append(Row("damping", n, bar_ns / 1e3, base_ns / 1e3))

    if not (robot.manager.commands_finite and base.finite):
        raise SystemExit("bench: commands were not finite")
    active = robot.manager.active_controllers()
    if active != ["joint_state_broadcaster", "damping_controller"] or robot.manager.fallback_events:
        raise SystemExit(f"bench: unexpected controllers {active}")
    robot.manager.shutdown()
    return rows


def profile(n: int, iterations: int) -> None:
    """cProfile the bar tick with standby active (``--profile``)."""
    import cProfile
    import pstats

    robot = build_robot(n)
    switch(robot, ["standby_controller"], ["zero_torque_controller"])
    tick = bar_tick(robot)
    time_per_call_ns(tick, 200)
    prof = cProfile.Profile()
    prof.runcall(time_per_call_ns, tick, iterations)
    pstats.Stats(prof).sort_stats("tottime").print_stats(25)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2000, help="ticks per repeat")
    parser.add_argument("--repeats", type=int, default=9, help="repeats (median is reported)")
    parser.add_argument("--joints", type=int, nargs="+", default=list(JOINT_COUNTS))
    parser.add_argument(
        "--profile", action="store_true", help="cProfile the bar standby tick instead"
    )
    args = parser.parse_args(argv)
    if args.iterations < 1 or args.repeats < 1 or min(args.joints) < 1:
        parser.error("--iterations, --repeats and --joints must be >= 1")
    if args.profile:
        for n in args.joints:
            print(f"--- {n} joints, standby active, {args.iterations} ticks")
            profile(n, args.iterations)
        return 0

    print(
        f"bench/tick.py: one control tick, bar vs. hand-written numpy "
        f"(median of {args.repeats} x {args.iterations} ticks)"
    )
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"{platform.machine()}, {os.cpu_count()} CPUs"
    )
    print()
    header = ("controller", "joints", "bar µs/tick", "numpy µs/tick", "ratio")
    print("{:<10} {:>6} {:>12} {:>14} {:>7}".format(*header))
    rows: list[Row] = []
    for n in args.joints:
        for row in bench_joints(n, args.iterations, args.repeats):
            rows.append(row)
            print(
                f"{row.controller:<10} {row.joints:>6} {row.bar_us:>12.2f} "
                f"{row.base_us:>14.2f} {row.ratio:>6.2f}x",
                flush=True,
            )
    print()
    worst = max(rows, key=lambda r: r.ratio)
    verdict = "met" if worst.ratio <= AIM else "NOT met"
    print(
        f"aim: ratio <= {AIM:g}x -- {verdict} "
        f"(worst {worst.ratio:.2f}x: {worst.controller}, {worst.joints} joints)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
