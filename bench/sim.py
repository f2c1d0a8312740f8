"""The simulated tick: bar's full stack in MuJoCo against a bare mj_step + numpy loop.

For 12, 23 and 48 joints, in the same run:

* **bar stack**: ``bar sim``'s loop (``ControlLoop.tick``) with everything — statechart
  and mode manager, controller manager, safety monitor, standby controller holding its
  pose, broadcaster, command limiter, MuJoCo hardware (the MIT law as affine actuators,
  two physics steps per ``mj_step`` call);
* **bare loop**: what deployment scripts usually do — ``mj_step`` once per physics step,
  with the MIT law computed in numpy from a fixed target in between, at the same rates
  (500 Hz control, 1 kHz physics), on the same model.

23 joints is bar_lite (configs/bar_lite.yaml). 12 and 48 are made here: an MJCF of four
limbs of hinge joints on a fixed torso, with an IMU site (framequat, gyro, accelerometer),
the same options as bar_lite (1 ms, implicitfast, the same joint damping), turned into a
robot file by ``bar init`` in a temporary directory.

The two sides take turns, chunk by chunk (``--chunk`` ticks each), ``--repeats`` times, so
machine load falls on both alike. Every tick is timed on its own (``perf_counter_ns``, the
same two calls on both sides); each side's figure is the median over all its ticks, which
leaves out the ticks the OS preempted (on a shared machine a mean is mostly other people's
work). The means are printed beside it.
Aim: stack ≤ 1.25 × bare at every size (moonshot 1.1 ×).

    python bench/sim.py [--joints 12 23 48] [--repeats 101] [--chunk 100]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from bar.hardware import MujocoHardware
from bar.runtime import ControlLoop, build_stack
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/bar_lite.yaml"
AIM = 1.25
MOONSHOT = 1.1
WARMUP_S = 2.0
"""Simulated seconds each side runs before timing (caches, the standby ramp under way)."""


def limbs_model(n: int) -> str:
    """MJCF: ``n`` hinge joints in four limbs hanging from a fixed torso, with an IMU."""
    counts = [n // 4 + (1 if i < n % 4 else 0) for i in range(4)]
    axes = ("0 1 0", "1 0 0", "0 0 1")  # pitch, roll, yaw in turn, like a real limb
    limbs, k = [], 0
    for limb, count in enumerate(counts):
        x, y = 0.12 * (limb % 2 * 2 - 1), 0.1 * (limb // 2 * 2 - 1)
        opened = ""
        for j in range(count):
            pos = f"{x} {y} -0.1" if j == 0 else "0 0 -0.12"
            opened += (f'<body name="limb{limb}_{j}" pos="{pos}">'
                       f'<joint name="joint_{k:02d}" axis="{axes[j % 3]}" range="-1.5 1.5"/>'
                       '<geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.03"/>')
            k += 1
        limbs.append(opened + "</body>" * count)
    height = 0.35 + 0.12 * max(counts)
    return f"""<mujoco model="limbs{n}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint type="hinge" damping="0.5" armature="0.01" frictionloss="0.1"/>
    <geom contype="1" conaffinity="0" density="1000"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1" contype="1" conaffinity="1"/>
    <body name="torso" pos="0 0 {height:.3f}">
      <geom type="box" size="0.15 0.15 0.1"/>
      <site name="imu"/>
      {"".join(limbs)}
    </body>
  </worldbody>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>
"""


def robot_file(n: int, directory: Path) -> Path:
    """The robot file for ``n`` joints: bar_lite for 23, else ``bar init`` on limbs_model."""
    if n == 23:
        return CONFIG
    from bar.cli.main import main

    model = directory / f"limbs{n}.xml"
    model.write_text(limbs_model(n))
    robot = directory / f"limbs{n}.yaml"
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        code = main(["init", "--from-mjcf", str(model), "-o", str(robot), "--force"])
    if code != 0:
        raise SystemExit(f"bar init failed for {n} joints:\n{out.getvalue()}")
    return robot


Run = Callable[[int], list[int]]
"""Runs that many control ticks; returns each one's wall time, ns."""


def stack_runner(path: Path) -> tuple[Run, Callable[[], None]]:
    """The full stack in standby; the runner and a check that it is still in standby."""
    report = validate_path(path)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    mm = stack.mode_manager
    assert mm.trigger("damp").success and mm.trigger("load").success
    tick = loop.tick
    clock = time.perf_counter_ns

    def run(ticks: int) -> list[int]:
        spent = [0] * ticks
        for i in range(ticks):
            t0 = clock()
            tick()
            spent[i] = clock() - t0
        return spent

    def check() -> None:
        assert mm.state == "standby", mm.state
        assert stack.safety.status.ok, stack.safety.status.message

    return run, check


def bare_runner(path: Path) -> Run:
    """A bare mj_step + numpy MIT-law loop on the same model, holding standby's last pose."""
    report = validate_path(path)
    assert report.loaded is not None
    robot = report.loaded.robot
    hw = MujocoHardware(report.loaded.config.hardware, robot.joint_limits(), path.parent)
    model, data = hw.model, hw.data
    model.actuator_biasprm[:] = 0.0  # the bare loop writes torque to ctrl itself
    qi, di = hw._qpos_index, hw._dof_index
    standby = report.loaded.params["standby_controller"]
    target = np.array(standby.pose_segments[max(standby.pose_segments)])
    kp = np.array(standby.target_stiffness)
    kd = np.array(standby.target_damping)
    limit = np.array([j.effort_limit for j in robot.joints])
    rate = report.loaded.config.controller_manager.update_rate
    substeps = round(1.0 / rate / model.opt.timestep)
    tau = np.zeros(len(target))

    clock = time.perf_counter_ns

    def run(ticks: int) -> list[int]:
        spent = [0] * ticks
        for i in range(ticks):
            t0 = clock()
            q = data.qpos[qi]  # one state read per control tick, like a deployment script
            for _ in range(substeps):
                q = data.qpos[qi]
                dq = data.qvel[di]
                np.clip(kp * (target - q) - kd * dq, -limit, limit, out=tau)
                data.ctrl[:] = tau
                mujoco.mj_step(model, data)
            spent[i] = clock() - t0
        return spent

    return run


def measure(path: Path, repeats: int, chunk: int) -> tuple[Stats, Stats]:
    """The bare loop's and the stack's µs per tick, taking turns chunk by chunk."""
    stack, check = stack_runner(path)
    bare = bare_runner(path)
    warmup = round(WARMUP_S * 500)
    stack(warmup)
    bare(warmup)
    stack_ns: list[int] = []
    bare_ns: list[int] = []
    for i in range(repeats):
        # Alternate who goes first, so neither always runs right after the other's caches.
        order = ((bare, bare_ns), (stack, stack_ns)) if i % 2 else \
            ((stack, stack_ns), (bare, bare_ns))
        for run, into in order:
            into += run(chunk)
    check()
    return Stats.of(bare_ns), Stats.of(stack_ns)


@dataclass(frozen=True)
class Stats:
    """One side's ticks: the median (the figure compared) and the mean, µs."""

    median: float
    mean: float

    @classmethod
    def of(cls, ns: list[int]) -> Stats:
        """From per-tick wall times in ns."""
        return cls(statistics.median(ns) / 1000.0, statistics.fmean(ns) / 1000.0)


def main() -> None:
    """Measure every size and print both sides, the ratio and the aim."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--joints", type=int, nargs="+", default=[12, 23, 48])
    parser.add_argument("--repeats", type=int, default=101, help="chunks per side")
    parser.add_argument("--chunk", type=int, default=100, help="control ticks per chunk")
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"simulated tick, 500 Hz control / 1 kHz physics; median of {args.repeats} chunks "
          f"of {args.chunk} ticks per side, taking turns")
    print(f"python {platform.python_version()}, numpy {np.__version__}, mujoco "
          f"{mujoco.__version__}, {os.cpu_count()} cpus, load average {load:.2f} at start")
    print(f"{'joints':>6}  {'bare µs/tick':>12}  {'bar µs/tick':>11}  {'ratio':>6}  aim"
          f"            (means: bare, bar, ratio)")
    met = True
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.joints:
            bare, stack = measure(robot_file(n, Path(tmp)), args.repeats, args.chunk)
            ratio = stack.median / bare.median
            met = met and ratio <= AIM
            verdict = ("met, moonshot too" if ratio <= MOONSHOT else "met" if ratio <= AIM
                       else "NOT met")
            print(f"{n:>6}  {bare.median:>12.1f}  {stack.median:>11.1f}  {ratio:>5.2f}x  "
                  f"<= {AIM}x: {verdict:<17}  ({bare.mean:.1f}, {stack.mean:.1f}, "
                  f"{stack.mean / bare.mean:.2f}x)", flush=True)
    load_end = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average {load_end:.2f} at end; aim (<= {AIM}x at every size) "
          f"{'met' if met else 'NOT met'}")
    sys.exit(0 if met else 1)


if __name__ == "__main__":
    main()
