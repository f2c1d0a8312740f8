"""``bar init --from-mjcf MODEL.xml -o robot.yaml``: a starting robot file from any MJCF.

MJCF or URDF (MuJoCo compiles both). It says which keyframe the standby pose comes from,
which joints had to be clamped inside their ranges, and warns when a floating robot has no
floor to stand on; then it validates the files it wrote, as ``bar validate`` would.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from bar.config.from_mjcf import (
    inspect_model,
    parse_motor_choices,
    velocity_sources,
    write_robot_files,
)
from bar.errors import BarError, HardwareError
from bar.validation import validate_path


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("init", help="write a starting robot file for an MJCF (or URDF) model")
    p.add_argument("--from-mjcf", required=True, metavar="MODEL.xml",
                   help="an MJCF file, or a URDF (MuJoCo reads both)")
    p.add_argument("-o", "--output", required=True, metavar="robot.yaml")
    p.add_argument("--name", help="robot name (default: the model file's stem)")
    p.add_argument("--base", choices=("auto", "fixed", "floating"), default="auto",
                   help="auto: floating if the model has a free joint, else fixed")
    p.add_argument("--keyframe", metavar="NAME",
                   help="the standing pose and initial state (default: the keyframe named "
                        "home, stand or standing, else the first)")
    p.add_argument("--motor", action="append", default=[], metavar="[JOINTS=]PRESET",
                   help="the joints' motor, for their velocity limits: a preset (DM8009, "
                        "G1_7520_22, ...) or a family matched by effort (damiao, unitree_g1, "
                        "...); JOINTS= (a name or glob, e.g. 'left_knee*=DM8009') for some "
                        "joints only; repeatable, the last that names a joint wins. Default: "
                        "the URDF's limit, else the preset the joint's effort matches "
                        "(docs/hardware.md)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--policy", metavar="FILE.onnx",
                   help="a policy to run: locomotion runs it in-process, remote from "
                        "`bar policy run`; standby pose and gains come from it")
    p.add_argument("--policy-metadata", metavar="META",
                   help="the policy's metadata when not in the file (deploy.yaml, meta.json, "
                        "meta.yaml)")
    p.set_defaults(run=run)


def _floor_warning(model: Path) -> str:
    scenes = [p.name for p in sorted(model.parent.glob("scene*.xml")) if p != model]
    hint = f"; {', '.join(scenes)} next to it may add one" if scenes else ""
    return (f"warning: {model.name} has no floor (no geometry outside the robot): the floating "
            f"robot will fall freely once released and bar sim will stop with an error{hint}")


def _with_policy(robot: Path, policy: Path, metadata: str | None) -> None:
    """Make the written robot file run ``policy`` (bar/config/from_policy.py)."""
    from bar.config.from_policy import apply_policy

    try:
        text, plan = apply_policy(robot.read_text(), robot, policy,
                                  Path(metadata) if metadata else None)
    except ValueError as exc:
        raise BarError(str(exc)) from None
    robot.write_text(text)
    for note in plan.notes:
        print(f"note: {note}")
    if plan.converted is not None:
        print(f"wrote {plan.converted}: {policy.name} with bar's metadata (from {plan.kind})")
    print(f"policy: {plan.policy_ref} ({plan.kind} metadata, {plan.observation_dim} "
          "observations) in locomotion (in-process) and remote (bar policy run); standby "
          "pose and gains from it; the support lets go on entering either")


def run(args: argparse.Namespace) -> int:
    """Write the files, then validate them as bar validate would."""
    model = Path(args.from_mjcf)
    try:
        info = inspect_model(model, keyframe=args.keyframe,
                             motors=parse_motor_choices(args.motor))
        robot, chart = write_robot_files(
            model, Path(args.output), args.name, args.base, args.force, info=info
        )
    except (FileExistsError, ValueError) as exc:
        raise BarError(str(exc)) from None
    except HardwareError:
        raise
    if args.policy_metadata and not args.policy:
        raise BarError("--policy-metadata needs --policy FILE.onnx")
    if args.policy:
        _with_policy(robot, Path(args.policy), args.policy_metadata)
    print(f"wrote {robot} and {chart}")
    if info.keyframe is not None:
        print(f"standby pose and initial state: keyframe {info.keyframe!r} "
              f"(keyframes: {', '.join(info.keyframes)})")
    else:
        print("standby pose and initial state: the model's reference pose (it has no keyframe)")
    if info.clamped:
        print(f"{len(info.clamped)} joint(s) start outside their range and were clamped inside "
              "it:")
        for line in info.clamped:
            print(f"  {line}")
    actuated = sum(j.gains_from == "actuator" for j in info.joints)
    print(f"gains: {actuated} joint(s) from the model's position actuators, "
          f"{len(info.joints) - actuated} from their inertia")
    print(f"velocity limits: {velocity_sources(info.joints)} (each joint's comment in "
          f"{robot.name} says which)")
    if info.imu:
        print(f"IMU: {info.imu}")
    if info.euler:
        print("integrator: implicitfast instead of the model's Euler (hardware.integrator), "
              "which would integrate the MIT damping explicitly and shake light joints")
    base = args.base if args.base != "auto" else ("floating" if info.floating else "fixed")
    if base == "floating" and not info.has_floor:
        print(_floor_warning(model))
    # The clamped joints were listed above; the hardware's own warning would repeat them.
    hardware_log = logging.getLogger("bar.hardware.mujoco")
    level = hardware_log.level
    hardware_log.setLevel(logging.ERROR)
    try:
        report = validate_path(robot)
    finally:
        hardware_log.setLevel(level)
    for problem in report.problems:
        print(problem)
    if report.problems:
        print(f"{robot}: {len(report.problems)} problems (please report this as a bar bug)")
        return 1
    print(f"{robot}: OK — try: bar sim {robot}")
    return 0
