"""holosoma's locomotion policies: the observation layout holosoma_inference declares.

holosoma's ONNX files carry JSON-valued ``dof_names``, ``kp``, ``kd`` and
``command_ranges`` but not the observation layout, the default pose, the action scale or
the period: holosoma_inference keeps those in its config values. They are copied here,
from ``holosoma_inference`` 0.1.3 (PyPI), ``config/config_values/observation.py``
(``loco_g1_29dof``, ``loco_t1_29dof``), ``robot.py`` (``default_dof_angles``) and
``task.py`` (``locomotion``: ``rl_rate`` 50, ``policy_action_scale`` 0.25,
``gait_period`` 1.0), and chosen by the file's ``dof_names``.

holosoma packs the terms of a group **sorted by name** (``policies/base.py``,
``obs_terms_sorted``), each multiplied by its scale; ``sin_phase``/``cos_phase`` are the
two feet's phases (``policies/locomotion.py``), bar's ``foot_phase`` term.
"""

from __future__ import annotations

import math
from typing import Any

G1_29DOF_JOINTS = (
    "left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint",
    "left_knee_joint", "left_ankle_pitch_joint", "left_ankle_roll_joint",
    "right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint",
    "right_knee_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint",
    "waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint", "left_shoulder_yaw_joint",
    "left_elbow_joint", "left_wrist_roll_joint", "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint",
    "right_elbow_joint", "right_wrist_roll_joint", "right_wrist_pitch_joint",
    "right_wrist_yaw_joint",
)
T1_29DOF_JOINTS = (
    "AAHead_yaw", "Head_pitch",
    "Left_Shoulder_Pitch", "Left_Shoulder_Roll", "Left_Elbow_Pitch", "Left_Elbow_Yaw",
    "Left_Wrist_Pitch", "Left_Wrist_Yaw", "Left_Hand_Roll",
    "Right_Shoulder_Pitch", "Right_Shoulder_Roll", "Right_Elbow_Pitch", "Right_Elbow_Yaw",
    "Right_Wrist_Pitch", "Right_Wrist_Yaw", "Right_Hand_Roll",
    "Waist",
    "Left_Hip_Pitch", "Left_Hip_Roll", "Left_Hip_Yaw",
    "Left_Knee_Pitch", "Left_Ankle_Pitch", "Left_Ankle_Roll",
    "Right_Hip_Pitch", "Right_Hip_Roll", "Right_Hip_Yaw",
    "Right_Knee_Pitch", "Right_Ankle_Pitch", "Right_Ankle_Roll",
)

_PHASE = {"period_s": 1.0, "offsets": [0.0, math.pi], "stand_below": 0.01}


def _loco_terms(ang_vel_scale: float, dof_vel_scale: float) -> list[dict[str, Any]]:
    # Alphabetical, as holosoma packs them: actions, base_ang_vel, command_ang_vel,
    # command_lin_vel, cos_phase, dof_pos, dof_vel, projected_gravity, sin_phase.
    return [
        {"name": "last_action"},
        {"name": "base_angular_velocity", "scale": ang_vel_scale},
        {"name": "velocity_command", "params": {"components": ["yaw_rate"]}},
        {"name": "velocity_command", "params": {"components": ["vx", "vy"]}},
        {"name": "foot_phase", "params": {"function": "cos", **_PHASE}},
        {"name": "joint_position"},
        {"name": "joint_velocity", "scale": dof_vel_scale},
        {"name": "projected_gravity"},
        {"name": "foot_phase", "params": {"function": "sin", **_PHASE}},
    ]


HOLOSOMA_LOCO: dict[str, dict[str, Any]] = {
    "g1_29dof": {
        "joint_names": G1_29DOF_JOINTS,
        "default_joint_position": [
            -0.312, 0.0, 0.0, 0.669, -0.363, 0.0,
            -0.312, 0.0, 0.0, 0.669, -0.363, 0.0,
            0.0, 0.0, 0.0,
            0.2, 0.2, 0.0, 0.6, 0.0, 0.0, 0.0,
            0.2, -0.2, 0.0, 0.6, 0.0, 0.0, 0.0,
        ],
        "observations": _loco_terms(0.25, 0.05),
    },
    "t1_29dof": {
        "joint_names": T1_29DOF_JOINTS,
        "default_joint_position": [
            0.0, 0.0,
            0.2, -1.35, 0.0, -0.5, 0.0, 0.0, 0.0,
            0.2, 1.35, 0.0, 0.5, 0.0, 0.0, 0.0,
            0.0,
            -0.2, 0.0, 0.0, 0.4, -0.25, 0.0,
            -0.2, 0.0, 0.0, 0.4, -0.25, 0.0,
        ],
        "observations": _loco_terms(1.0, 0.1),
    },
}
"""holosoma_inference's loco presets, by robot type."""

HOLOSOMA_ACTION_SCALE = 0.25
HOLOSOMA_POLICY_DT = 1.0 / 50
HOLOSOMA_RANGE_KEYS = {"lin_vel_x": "lin_vel_x", "lin_vel_y": "lin_vel_y",
                       "ang_vel_yaw": "ang_vel_z", "ang_vel_z": "ang_vel_z"}
"""holosoma's command_ranges keys → bar's command_ranges keys (heading is not a range)."""


def loco_preset(joint_names: list[str]) -> tuple[str, dict[str, Any]] | None:
    """The holosoma loco preset whose joints are exactly ``joint_names`` (same order)."""
    for robot, preset in HOLOSOMA_LOCO.items():
        if tuple(joint_names) == preset["joint_names"]:
            return robot, preset
    return None
