"""RLPolicyController running an ONNX policy in the control loop (rig, 500 Hz)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from policy.policy_files import bar_policy, metadata

from bar.control import DAMPING, POSITION, STIFFNESS, ReturnType
from bar.controllers import RLPolicyController
from bar.controllers.rl_policy import RLPolicyParams, onnx_problems
from bar.msgs import Imu

from .conftest import JOINTS, N, Rig

NAME = "rl_policy_controller"
TYPE = "bar/RLPolicyController"
META = metadata()


def params(policy: Path, **overrides: Any) -> dict[str, Any]:
    p: dict[str, Any] = {
        "joints": list(JOINTS),
        "default_joint_position": META.default_joint_position,
        "action_scale": META.action_scale,
        "stiffness": META.stiffness,
        "damping": META.damping,
        "observation_dim": 2 * N,
        "action_dim": N,
        "policy": str(policy),
    }
    p.update(overrides)
    return p


def counting_policy(tmp_path: Path, **meta: Any) -> Path:
    """actions = last_action + 1: the action counts the inferences."""
    weights = np.zeros((2 * N, N))
    weights[N:] = np.eye(N)
    return bar_policy(tmp_path / "count.onnx", metadata(**meta), weights=weights, bias=[1.0] * N)


def test_infers_every_policy_dt_and_holds_between(rig: Rig, tmp_path: Path) -> None:
    controller = rig.add(NAME, TYPE, params(counting_policy(tmp_path)))
    assert isinstance(controller, RLPolicyController)
    assert controller.ticks_per_step == 10  # 0.02 s at 500 Hz
    rig.switch(activate=[NAME])
    positions = []
    for _ in range(25):
        rig.step()
        positions.append(rig.commands[0, POSITION])
    q0, scale = META.default_joint_position[0], META.action_scale[0]
    # first tick infers (action 1), tick 10 (action 2), tick 20 (action 3)
    expected = [q0 + scale * (1 + k // 10) for k in range(25)]
    np.testing.assert_allclose(positions, expected, rtol=1e-6)
    np.testing.assert_allclose(rig.commands[:, STIFFNESS], META.stiffness)
    np.testing.assert_allclose(rig.commands[:, DAMPING], META.damping)
    assert controller.engine is not None and controller.engine.steps == 3


def test_reactivation_starts_a_new_episode(rig: Rig, tmp_path: Path) -> None:
    rig.add(NAME, TYPE, params(counting_policy(tmp_path)))
    for _ in range(2):
        rig.switch(activate=[NAME])
        rig.step(11)
        rig.switch(deactivate=[NAME])
    rig.switch(activate=[NAME])
    rig.step()
    q0, scale = META.default_joint_position[0], META.action_scale[0]
    assert rig.commands[0, POSITION] == pytest.approx(q0 + scale * 1.0)


def test_nan_action_falls_back_to_damping_in_the_same_cycle(rig: Rig, tmp_path: Path) -> None:
    path = bar_policy(tmp_path / "nan.onnx", META, bias=[0.0, float("nan"), 0.0, 0.0])
    rig.add("damping_controller", "bar/DampingController", {"joints": list(JOINTS)})
    rig.add(NAME, TYPE, params(path), fallback_controllers=["damping_controller"])
    rig.switch(activate=[NAME])
    rig.t += 0.002
    events = rig.manager.update(rig.t, 0.002)
    assert [e.failed for e in events] == [NAME]
    assert rig.manager.active_controllers() == ["damping_controller"]
    assert np.isfinite(rig.commands).all()
    assert not rig.commands[:, STIFFNESS].any()  # damping writes no stiffness


def test_params_that_disagree_with_the_file_fail_configure(
    rig: Rig, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    stiff = [100.0, 80.0, 40.0, 20.0]
    rig.manager.load_controller(NAME, TYPE, params(counting_policy(tmp_path), stiffness=stiff))
    assert rig.manager.configure_controller(NAME) is ReturnType.ERROR
    assert "stiffness for elbow is 20.0 in rl_policy_controller.params; count.onnx" \
           " (bar.policy.v1) says 15.0" in caplog.text


def test_dims_are_checked_against_the_file(tmp_path: Path) -> None:
    p = RLPolicyParams.model_validate(params(counting_policy(tmp_path), observation_dim=9))
    problems = dict(onnx_problems(p, tmp_path, 500.0))
    assert problems["observation_dim"] == ("observation_dim is 9; count.onnx packs 8 "
                                           "(joint_position×4, last_action×4)")


def test_policy_dt_must_be_whole_ticks(tmp_path: Path) -> None:
    p = RLPolicyParams.model_validate(params(counting_policy(tmp_path, policy_dt=0.0125)))
    problems = dict(onnx_problems(p, tmp_path, 500.0))
    assert "6.25 control ticks at 500 Hz; it must be a whole number" in problems["policy"]


def test_a_policy_that_reads_the_imu_refuses_to_activate_without_it(
    rig: Rig, tmp_path: Path
) -> None:
    meta = metadata(observations=[{"name": "projected_gravity"}, {"name": "joint_position"}])
    weights = np.zeros((3 + N, N))
    weights[2, 0] = 1.0  # action 0 = projected gravity z
    path = bar_policy(tmp_path / "imu.onnx", meta, weights=weights)
    rig.add(NAME, TYPE, params(path, observation_dim=3 + N))
    assert rig.manager.switch_controller(activate=[NAME]).ok is False
    rig.bus.publisher("/imu/data").publish(Imu())
    rig.switch(activate=[NAME])
    rig.step()
    q0, scale = META.default_joint_position[0], META.action_scale[0]
    assert rig.commands[0, POSITION] == pytest.approx(q0 - scale)  # upright: g_z = -1


def test_an_inference_tick_allocates_no_array(rig: Rig, tmp_path: Path) -> None:
    """Every tick infers (policy_dt = one tick) and reads an IMU; tracemalloc, no timer."""
    from policy.allocations import EMPTY_ARRAY, peak_above_start

    terms = [{"name": "joint_position"}, {"name": "last_action"},
             {"name": "base_angular_velocity"}, {"name": "projected_gravity"}]
    meta = metadata(policy_dt=1.0 / 500.0, observations=terms)
    weights = np.random.default_rng(0).normal(0.0, 0.2, (2 * N + 6, N))
    path = bar_policy(tmp_path / "p.onnx", meta, weights=weights)
    controller = rig.add(NAME, TYPE, params(path, observation_dim=2 * N + 6))
    assert controller.ticks_per_step == 1
    rig.bus.publisher("/imu/data").publish(
        Imu(orientation=np.array([0.99, 0.0, 0.14, 0.0]), angular_velocity=np.array(
            [0.1, -0.2, 0.3])))
    rig.set_state(position=[0.2, -0.5, 0.3, 1.0], velocity=[0.1, 0.0, -0.1, 0.2])
    rig.switch(activate=[NAME])

    def tick(k: int) -> object:
        assert controller.update(0.002 * k, 0.002) is ReturnType.OK
        return None

    peak = peak_above_start(tick, 200)
    assert peak < EMPTY_ARRAY, f"an inference tick allocated {peak} bytes at its peak"
    assert controller.engine is not None and controller.engine.steps >= 200
    assert np.any(controller.command[:, POSITION] != META.default_joint_position)
