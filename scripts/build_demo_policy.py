"""Build configs/policies/demo_arm_swing.onnx: bar_lite's demo policy. It is NOT learned.

Every weight is computed here, by hand, from a wanted motion: the arms swing like a
walker's (shoulders in antiphase, ±0.4 rad; elbows flexing with the swing, ±0.25 rad) with
a period of 2 s, around the piano-ready pose, the legs and waist held still. The policy
observes

    phase_clock (2: sin, cos of 2πt/2 s) · joint_position (23) · joint_velocity (23, ×0.05)

and outputs 23 actions, position = q_default + 0.25 · action:

    action = W_phase · [sin, cos] − 0.5 · (scaled joint velocity of that arm joint)

clipped to ±2. So it is a clock driving the arms with a touch of velocity feedback —
deterministic, visible in `bar sim --viewer` or its plot, and the same file runs
in-process (START_LOCOMOTION, rl_policy_controller) and in `bar policy run`
(START_REMOTE). Run from the repository root:

    .venv/bin/python scripts/build_demo_policy.py [--check]

``--check`` exits 1 if the shipped file differs from what this script builds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from bar.config import load_config
from bar.policy.build import mlp_policy
from bar.policy.metadata import METADATA_KEY, PolicyMetadata

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "bar_lite.yaml"
OUT = ROOT / "configs" / "policies" / "demo_arm_swing.onnx"
PERIOD_S = 2.0
POLICY_DT = 0.02
ACTION_CLIP = 2.0
VELOCITY_SCALE = 0.05
VELOCITY_GAIN = 0.5
# joint: (amplitude of sin, amplitude of cos), in radians of joint motion
SWING = {
    "left_shoulder_pitch": (0.4, 0.0),
    "right_shoulder_pitch": (-0.4, 0.0),
    "left_elbow": (0.25, 0.0),
    "right_elbow": (-0.25, 0.0),
    "left_shoulder_roll": (0.0, 0.1),
    "right_shoulder_roll": (0.0, -0.1),
}


def build() -> tuple[bytes, PolicyMetadata]:
    """The model bytes and its metadata, from bar_lite's rl_policy_controller params."""
    loaded = load_config(CONFIG)
    params = loaded.params["rl_policy_controller"]
    joints = list(params.joints)  # type: ignore[attr-defined]
    n = len(joints)
    scale = np.asarray(params.action_scale)  # type: ignore[attr-defined]
    meta = PolicyMetadata(
        joint_names=joints,
        default_joint_position=list(params.default_joint_position),  # type: ignore[attr-defined]
        action_scale=list(scale),
        stiffness=list(params.stiffness),  # type: ignore[attr-defined]
        damping=list(params.damping),  # type: ignore[attr-defined]
        policy_dt=POLICY_DT,
        observations=[
            {"name": "phase_clock", "params": {"period_s": PERIOD_S}},
            {"name": "joint_position"},
            {"name": "joint_velocity", "scale": VELOCITY_SCALE},
        ],
        description=("bar demo: NOT a learned policy. Hand-computed weights swing the arms "
                     f"with a {PERIOD_S} s period (scripts/build_demo_policy.py)."),
    )
    obs = 2 + n + n
    w = np.zeros((obs, n))
    for joint, (a_sin, a_cos) in SWING.items():
        j = joints.index(joint)
        w[0, j] = a_sin / scale[j]
        w[1, j] = a_cos / scale[j]
        w[2 + n + j, j] = -VELOCITY_GAIN
    model = mlp_policy([(w, np.zeros(n))], clip=ACTION_CLIP,
                       metadata={METADATA_KEY: meta.to_json()})
    return model.SerializeToString(), meta  # type: ignore[attr-defined]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if the shipped file is not what this script builds")
    args = parser.parse_args()
    data, meta = build()
    if args.check:
        same = OUT.is_file() and OUT.read_bytes() == data
        print(f"{OUT.relative_to(ROOT)}: {'up to date' if same else 'differs; rebuild it'}")
        return 0 if same else 1
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_bytes(data)
    print(f"wrote {OUT.relative_to(ROOT)}: {len(meta.joint_names)} joints, policy_dt "
          f"{meta.policy_dt} s, not learned")
    return 0


if __name__ == "__main__":
    sys.exit(main())
