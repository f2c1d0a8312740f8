"""The robot file's ``policy_runner:`` section: what ``bar policy run`` runs, and how.

The runner is the out-of-process tier: it reads the same ONNX files as
RLPolicyController and publishes MITCommand to ``controller`` (a
``bar/RemotePolicyController``), in that controller's joint order. ``type`` names a runner
type (:mod:`bar.policy.runner_types`): bar's or a ``bar.runners`` plugin's.
The runners themselves are the application in :mod:`bar.runtime.runner`; this schema is
here, below the config package, because the robot file's model includes it.
"""

from __future__ import annotations

from pydantic import Field, field_validator

from bar.policy.errors import PolicyError
from bar.policy.inputs import PolicyInputsSpec
from bar.policy.runner_types import DEFAULT_RUNNER, check_runner_type
from bar.spec import StrictSpec
from bar.topics import IMU, JOINT_STATES, PIANO_KEY_STATES


class PianoSpec(StrictSpec):
    """Where the piano runner learns which keys are down."""

    key_state_topic: str = Field(
        default=PIANO_KEY_STATES.name,
        description="JointState of the keys: name key_<MIDI note>, position the depression.",
    )
    key_name_prefix: str = Field(default="key_", description="Key joint names: prefix + note.")
    press_threshold: float = Field(
        default=0.5, ge=-10, le=10,
        description="A key whose position (the key joint's, [-10, 10]) is at least this is "
        "pressed.",
    )
    report_every_s: float = Field(
        default=5.0, gt=0, le=3600, description="Log the scores this often, s, (0, 3600]."
    )


class PolicyRunnerSpec(StrictSpec):
    """``policy_runner:`` — the policy ``bar policy run`` steps in its own process."""

    type: str = Field(default=DEFAULT_RUNNER,
                      description="The runner type: bar/PolicyRunner, bar/PianoPolicyRunner "
                                  "or a bar.runners plugin's name.")
    policy: str | None = Field(default=None,
                               description="ONNX file, relative to the robot file.")
    controller: str = Field(default="remote_policy_controller",
                            description="The RemotePolicyController that executes it.")
    joint_state_topic: str = JOINT_STATES.name
    imu_topic: str = IMU.name
    inputs: PolicyInputsSpec = Field(default_factory=PolicyInputsSpec)
    piano: PianoSpec = Field(default_factory=PianoSpec)

    @field_validator("type")
    @classmethod
    def _known_type(cls, value: str) -> str:
        try:
            check_runner_type(value)
        except PolicyError as exc:
            raise ValueError(str(exc)) from None  # pydantic locates it: policy_runner.type
        return value
