"""What a policy runner drives: :class:`RunnerTarget`, and the policy's fit to it.

A runner (``bar policy run``, :mod:`bar.runtime.runner`) never sees the robot file. The
layer that loads it builds a RunnerTarget (:func:`bar.config.policy_runner.runner_target`)
holding the few facts a runner needs — the RemotePolicyController's joints and staleness
window, the control rate, the robot's joint limits, the directory relative paths start
from, and the topics — and the runner library takes only that.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bar.control.limits import JointLimits
from bar.policy.checks import robot_problems, tick_problem
from bar.policy.engine import joint_map
from bar.policy.errors import PolicyError
from bar.policy.readers import MetadataReading
from bar.topics import CONTROL_MODE, CONTROLLER_COMMAND, IMU, JOINT_STATES, VELOCITY_COMMAND


@dataclass(frozen=True)
class RunnerTarget:
    """The controller a runner feeds, on the robot it runs on."""

    controller: str
    """The bar/RemotePolicyController that executes the runner's commands."""
    joints: tuple[str, ...]
    """That controller's joints, in its order (the order the runner publishes)."""
    stale_command_timeout_ms: float
    """The controller's staleness window: a policy step must be shorter."""
    update_rate: float
    """The stack's control rate (Hz): policy_dt must be a whole number of its ticks."""
    limits: tuple[JointLimits, ...]
    """The robot's joint limits (every joint, not only the controller's)."""
    base_dir: Path
    """Where relative paths in the runner's inputs start (the robot file's directory)."""
    joint_state_topic: str = JOINT_STATES.name
    imu_topic: str = IMU.name
    control_mode_topic: str = CONTROL_MODE.name
    velocity_command_topic: str = VELOCITY_COMMAND.name

    @property
    def command_topic(self) -> str:
        """Where the controller reads MITCommand."""
        return CONTROLLER_COMMAND.of(self.controller).name

    def topics_in(self) -> list[str]:
        """Topics every runner reads (what a bridge must bring in)."""
        return [self.joint_state_topic, self.imu_topic, self.control_mode_topic,
                self.velocity_command_topic]


def target_problems(target: RunnerTarget, policy: Path,
                    reading: MetadataReading) -> list[tuple[str, str]]:
    """(key, message) for what keeps ``policy`` from feeding ``target.controller``.

    The key is the ``policy_runner`` field the problem is reported under: ``policy`` (the
    file disagrees with the robot or the rate) or ``controller`` (with its joints).
    """
    meta = reading.metadata
    assert meta is not None
    name = policy.name
    out = [("policy", m) for m in robot_problems(meta, target.limits, name, reading.where)]
    try:
        joint_map(meta.joint_names, target.joints, target.controller)
    except PolicyError as exc:
        out.append(("controller", f"{name}: {exc}"))
    if problem := tick_problem(meta.policy_dt, target.update_rate):
        out.append(("policy", f"{name}: {problem}"))
    if meta.policy_dt > target.stale_command_timeout_ms / 1000.0:
        out.append(("policy", f"{name}: policy_dt {meta.policy_dt} s is longer than "
                              f"{target.controller}.stale_command_timeout_ms "
                              f"{target.stale_command_timeout_ms} ms: every command would go "
                              "stale before the next one"))
    return out

