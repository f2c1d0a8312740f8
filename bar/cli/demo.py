"""``bar demo [CONFIG]``: the operator's first session on mock hardware.

Zero torque, then damping, then standby until it finishes, each switch printed with its
time. It drives the controller manager directly; the statechart takes this over when the
mode manager runs the session.
"""

from __future__ import annotations

import argparse

from bar.cli.validate import DEFAULT_CONFIG
from bar.config import load_config
from bar.controllers import StandbyController
from bar.hardware import MockHardware, MockHardwareSpec
from bar.runtime import ControlLoop, build_stack


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("demo", help="run zero torque → damping → standby on mock hardware")
    p.add_argument("config", nargs="?", default=DEFAULT_CONFIG)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the session; 0 when standby finished."""
    loaded = load_config(args.config)
    robot = loaded.robot
    hardware = MockHardware(
        MockHardwareSpec(), robot.joint_names, [j.effort_limit for j in robot.joints]
    )
    stack = build_stack(loaded, hardware=hardware)
    loop = ControlLoop(stack)
    cm = stack.manager
    loop.start()
    t = stack.clock.now
    print(f"{t():7.3f} s  start: {', '.join(cm.active_controllers())}")

    def switch(to: str, frm: str) -> None:
        result = cm.switch_controller(activate=[to], deactivate=[frm])
        print(f"{t():7.3f} s  {frm} → {to}: {result.message}")

    loop.run_for(1.0)
    switch("damping_controller", "zero_torque_controller")
    loop.run_for(1.0)
    switch("standby_controller", "damping_controller")
    standby = cm.controller("standby_controller")
    assert isinstance(standby, StandbyController)
    done = loop.run_until(lambda: standby.is_finished, timeout=standby.total + 1.0)
    q = stack.hardware.state.position
    error = float(abs(q - standby.poses[-1]).max())
    print(f"{t():7.3f} s  standby finished: {done}; max pose error {error:.4f} rad")
    loop.stop()
    return 0 if done else 1
