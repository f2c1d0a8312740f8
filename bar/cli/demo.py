"""``bar demo [CONFIG]``: the operator's first session on mock hardware.

Through the statechart, with trigger calls as an operator would press buttons: zero
torque, DAMP, LOAD, wait until standby finishes, START_LOCOMOTION, DAMP, QUIT. Each
transition is printed with its time and cause.
"""

from __future__ import annotations

import argparse

from bar.cli.validate import DEFAULT_CONFIG
from bar.controllers import StandbyController
from bar.hardware import MockHardware, MockHardwareSpec
from bar.runtime import ControlLoop, build_stack
from bar.validation import load_validated


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("demo", help="run the operator's session on mock hardware")
    p.add_argument("config", nargs="?", default=DEFAULT_CONFIG)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the session; 0 when it went through every state and quit."""
    report = load_validated(args.config)
    robot = report.loaded.robot
    hardware = MockHardware(
        MockHardwareSpec(), robot.joint_names, [j.effort_limit for j in robot.joints]
    )
    stack = build_stack(report.loaded, hardware=hardware, chart=report.chart)
    loop = ControlLoop(stack)
    mm = stack.mode_manager
    loop.start()
    t = stack.clock.now
    print(f"{t():7.3f} s  start in {mm.state}: {', '.join(stack.manager.active_controllers())}")
    printed = 0

    def press(intent: str) -> None:
        nonlocal printed
        result = mm.trigger(intent)
        if not result.success:
            print(f"{t():7.3f} s  {result.message}")
        for record in mm.transitions[printed:]:
            print(f"{record.t:7.3f} s  {record.source} → {record.target}  ({record.event}, "
                  f"{record.cause})")
        printed = len(mm.transitions)

    loop.run_for(1.0)
    press("damp")
    loop.run_for(1.0)
    press("start_locomotion")  # refused: standby not finished (not even loaded)
    press("load")
    standby = stack.manager.controller("standby_controller")
    assert isinstance(standby, StandbyController)
    loop.run_until(lambda: standby.is_finished, timeout=standby.total + 1.0)
    loop.run_for(0.1)  # let the mode manager see the latched is_finished
    q = stack.hardware.state.position
    print(f"{t():7.3f} s  standby finished; max pose error "
          f"{float(abs(q - standby.poses[-1]).max()):.4f} rad")
    press("start_locomotion")
    loop.run_for(1.0)
    press("damp")
    loop.run_for(0.5)
    press("quit")
    loop.stop()
    visited = [r.target for r in mm.transitions]
    return 0 if visited == ["damping", "standby", "locomotion", "damping", "finished"] else 1
