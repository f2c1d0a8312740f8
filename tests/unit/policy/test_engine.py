"""PolicyEngine: joint order mapping, last action, episode reset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bar.policy.engine import PolicyEngine, joint_map
from bar.policy.errors import PolicyError
from bar.policy.onnx_model import OnnxPolicyModel

from .policy_files import JOINTS, N, bar_policy, metadata


def test_actions_are_mapped_by_name_into_the_controllers_order(tmp_path: Path) -> None:
    meta = metadata()
    bias = [1.0, 2.0, 3.0, 4.0]  # action i for policy joint i
    path = bar_policy(tmp_path / "p.onnx", meta, weights=np.zeros((2 * N, N)), bias=bias)
    target_order = ["elbow", "hip_pitch", "shoulder_roll", "knee"]
    engine = PolicyEngine(meta, OnnxPolicyModel(path), target_order)
    target = engine.step(0.0)
    assert target is not None
    by_name = {j: meta.default_joint_position[i] + meta.action_scale[i] * bias[i]
               for i, j in enumerate(JOINTS)}
    np.testing.assert_allclose(target, [by_name[j] for j in target_order], rtol=1e-6)
    np.testing.assert_allclose(engine.target_stiffness, [15.0, 100.0, 40.0, 80.0])


def test_action_clip_clamps_each_position_target_after_scale_and_offset(tmp_path: Path) -> None:
    # Bounds per policy joint; the second joint is not clipped.
    clip = [(-0.05, 0.05), None, (-1.0, -0.9), (0.0, 10.0)]
    meta = metadata().model_copy(update={"action_clip": clip})
    bias = [5.0, 5.0, 5.0, -5.0]  # far outside every bound
    path = bar_policy(tmp_path / "p.onnx", meta, weights=np.zeros((2 * N, N)), bias=bias)
    target_order = ["elbow", "hip_pitch", "shoulder_roll", "knee"]
    engine = PolicyEngine(meta, OnnxPolicyModel(path), target_order)
    target = engine.step(0.0)
    assert target is not None
    unclipped = {j: meta.default_joint_position[i] + meta.action_scale[i] * bias[i]
                 for i, j in enumerate(JOINTS)}
    expected = {j: unclipped[j] if clip[i] is None else min(max(unclipped[j], clip[i][0]),
                                                            clip[i][1])
                for i, j in enumerate(JOINTS)}
    np.testing.assert_allclose(target, [expected[j] for j in target_order], rtol=1e-6)
    assert expected[JOINTS[1]] == unclipped[JOINTS[1]]


def test_measured_state_is_read_in_the_controllers_order(tmp_path: Path) -> None:
    meta = metadata()
    path = bar_policy(tmp_path / "p.onnx", meta)  # actions = 0.5 (q - q0)
    target_order = list(reversed(JOINTS))
    engine = PolicyEngine(meta, OnnxPolicyModel(path), target_order)
    q_policy = np.array(meta.default_joint_position) + np.array([0.4, 0.0, 0.0, 0.0])
    engine.set_state(q_policy[::-1].copy(), np.zeros(N))
    engine.step(0.0)
    np.testing.assert_allclose(engine.action, [0.2, 0.0, 0.0, 0.0], atol=1e-6)


def test_last_action_feeds_the_next_step_and_reset_zeroes_it(tmp_path: Path) -> None:
    meta = metadata()
    weights = np.zeros((2 * N, N))
    weights[N:] = np.eye(N)  # actions = last_action + 1
    path = bar_policy(tmp_path / "p.onnx", meta, weights=weights, bias=[1.0] * N)
    engine = PolicyEngine(meta, OnnxPolicyModel(path), JOINTS)
    for expected in (1.0, 2.0, 3.0):
        engine.step(0.0)
        np.testing.assert_allclose(engine.action, [expected] * N)
    engine.reset()
    engine.step(0.0)
    np.testing.assert_allclose(engine.action, [1.0] * N)


def test_joint_sets_that_differ_are_named() -> None:
    with pytest.raises(PolicyError, match=r"the controller has \['ankle'\] which the policy"):
        joint_map(["knee", "hip"], ["knee", "ankle"], "the controller")
