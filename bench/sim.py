"""bar_lite in MuJoCo: the full stack against a bare hand-written loop, in the same run.

The stack: ``bar sim``'s loop with the statechart, controller manager, safety monitor and
standby controller holding the piano-ready pose (the operator's session up to standby).
The bare loop: what deployment scripts usually do — ``mj_step`` once per physics step with
the MIT law computed in numpy from a fixed target, at the same rates. Both run the same
number of simulated seconds; the script prints both real-time factors and their ratio.
Aim: the stack costs at most 1.25× the bare loop (ratio of wall times).

    python bench/sim.py [--seconds 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from bar.hardware import MujocoHardware
from bar.runtime import ControlLoop, build_stack
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/bar_lite.yaml"


def stack_seconds(sim_seconds: float) -> float:
    """Wall time of the full stack for ``sim_seconds`` (standby holding its pose)."""
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    mm = stack.mode_manager
    assert mm.trigger("damp").success and mm.trigger("load").success
    ticks = round(sim_seconds * stack.update_rate)
    t0 = time.perf_counter()
    for _ in range(ticks):
        loop.tick()
    wall = time.perf_counter() - t0
    assert mm.state == "standby", mm.state
    return wall


def bare_seconds(sim_seconds: float) -> float:
    """Wall time of a bare mj_step + numpy MIT-law loop for ``sim_seconds``."""
    report = validate_path(CONFIG)
    assert report.loaded is not None
    robot = report.loaded.robot
    hw = MujocoHardware(report.loaded.config.hardware, robot.joint_limits(), CONFIG.parent)
    model, data = hw.model, hw.data
    model.actuator_biasprm[:] = 0.0  # the bare loop writes torque to ctrl itself
    qi, di = hw._qpos_index, hw._dof_index
    standby = report.loaded.params["standby_controller"]
    target = np.array(standby.pose_segments[1])
    kp = np.array(standby.target_stiffness)
    kd = np.array(standby.target_damping)
    limit = np.array([j.effort_limit for j in robot.joints])
    rate = report.loaded.config.controller_manager.update_rate
    substeps = round(1.0 / rate / model.opt.timestep)
    ticks = round(sim_seconds * rate)
    tau = np.zeros(len(target))
    t0 = time.perf_counter()
    for _ in range(ticks):
        q = data.qpos[qi]  # one state read per control tick, like a deployment script
        for _ in range(substeps):
            q = data.qpos[qi]
            dq = data.qvel[di]
            np.clip(kp * (target - q) - kd * dq, -limit, limit, out=tau)
            data.ctrl[:] = tau
            mujoco.mj_step(model, data)
    return time.perf_counter() - t0


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    stack_runs, bare_runs = [], []
    for _ in range(args.repeats):  # interleaved so machine noise hits both alike
        stack_runs.append(stack_seconds(args.seconds))
        bare_runs.append(bare_seconds(args.seconds))
    stack_wall = statistics.median(stack_runs)
    bare_wall = statistics.median(bare_runs)
    print(f"bar_lite, {args.seconds:g} s simulated at 500 Hz control / 1 kHz physics, "
          f"median of {args.repeats}")
    print(f"  bare loop (mj_step + numpy MIT law): {bare_wall:7.3f} s wall, "
          f"real-time factor {args.seconds / bare_wall:6.1f}x")
    print(f"  bar stack (sim loop, full stack):    {stack_wall:7.3f} s wall, "
          f"real-time factor {args.seconds / stack_wall:6.1f}x")
    print(f"  ratio stack/bare: {stack_wall / bare_wall:.2f}x (aim <= 1.25x)")


if __name__ == "__main__":
    main()
