"""bar/RLPolicyController against the seed: pos_cmd = q_default + scale · action, gains."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from pydantic import ValidationError

from bar.control import (
    DAMPING,
    EFFORT,
    POSITION,
    STIFFNESS,
    VELOCITY,
    ControllerLoadError,
    ReturnType,
)
from bar.controllers import RLPolicyController, RLPolicyParams
from bar.msgs import Header, Imu
from bar.policy import ConstantHoldPolicy, Policy

from .conftest import JOINTS, N, Rig

NAME = "rl_policy_controller"
TYPE = "bar/RLPolicyController"

DEFAULT_POSITION = [0.1, -0.6, 0.25, 1.2]
ACTION_SCALE = [0.25, 0.5, 0.25, 1.0]
STIFFNESS_VALUES = [100.0, 80.0, 40.0, 15.0]
DAMPING_VALUES = [4.0, 3.0, 1.5, 0.5]


def rl_params(**overrides: Any) -> dict[str, Any]:
    params: dict[str, Any] = {
        "joints": list(JOINTS),
        "default_joint_position": DEFAULT_POSITION,
        "action_scale": ACTION_SCALE,
        "stiffness": STIFFNESS_VALUES,
        "damping": DAMPING_VALUES,
    }
    params.update(overrides)
    return params


def add_rl(rig: Rig, **overrides: Any) -> RLPolicyController:
    controller = rig.add(NAME, TYPE, rl_params(**overrides))
    assert isinstance(controller, RLPolicyController)
    return controller


class FixedActionPolicy:
    """A stand-in for an ONNX policy: always the same action, counting resets."""

    observation_dim = 0

    def __init__(self, action: list[float]) -> None:
        self.action_dim = len(action)
        self._action = np.asarray(action, dtype=float)
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def act(self, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._action


ACTION = [1.0, -0.4, 2.0, 0.3]


class FixedActionRLController(RLPolicyController):
    """RLPolicyController through its make_policy seam, the way the ONNX tier will plug in."""

    def make_policy(self) -> Policy:
        return FixedActionPolicy(ACTION)


def test_type_name_resolves_to_rl_policy_controller(rig: Rig) -> None:
    assert isinstance(add_rl(rig), RLPolicyController)


def test_dims_zero_fall_back_to_the_constant_hold_policy(rig: Rig) -> None:
    controller = add_rl(rig)
    assert isinstance(controller.policy, ConstantHoldPolicy)
    assert controller.policy.action_dim == N


def test_constant_hold_policy_holds_default_joint_position_with_gains_every_tick(
    rig: Rig,
) -> None:
    add_rl(rig)
    rig.set_state(position=[1.0, 1.0, 1.0, 1.0], velocity=[2.0, 2.0, 2.0, 2.0])
    rig.switch(activate=[NAME])
    expected = np.zeros((N, 5))
    expected[:, POSITION] = DEFAULT_POSITION
    expected[:, STIFFNESS] = STIFFNESS_VALUES
    expected[:, DAMPING] = DAMPING_VALUES
    for _ in range(4):
        rig.commands[:] = 9.0
        rig.step()
        np.testing.assert_allclose(rig.commands, expected)
        assert not rig.commands[:, [VELOCITY, EFFORT]].any()


def test_position_is_default_plus_action_scale_times_action(rig: Rig) -> None:
    rig.manager.registry.register("test/FixedActionRLController", FixedActionRLController)
    controller = rig.add(NAME, "test/FixedActionRLController", rl_params())
    rig.switch(activate=[NAME])
    rig.step()
    expected = np.asarray(DEFAULT_POSITION) + np.asarray(ACTION_SCALE) * np.asarray(ACTION)
    np.testing.assert_allclose(rig.commands[:, POSITION], expected)
    np.testing.assert_allclose(rig.commands[:, STIFFNESS], STIFFNESS_VALUES)
    np.testing.assert_allclose(rig.commands[:, DAMPING], DAMPING_VALUES)
    assert not rig.commands[:, [VELOCITY, EFFORT]].any()
    assert controller.policy.resets == 1  # reset on activation


def test_policy_is_reset_on_every_activation(rig: Rig) -> None:
    rig.manager.registry.register("test/FixedActionRLController", FixedActionRLController)
    controller = rig.add(NAME, "test/FixedActionRLController", rl_params())
    for _ in range(3):
        rig.switch(activate=[NAME])
        rig.step()
        rig.switch(deactivate=[NAME])
    assert controller.policy.resets == 3


def test_positive_dims_without_an_onnx_policy_are_refused_at_load(rig: Rig) -> None:
    with pytest.raises(ControllerLoadError, match="need a policy"):
        rig.manager.load_controller(NAME, TYPE, rl_params(observation_dim=10, action_dim=N))


def test_a_policy_with_zero_dims_is_refused(rig: Rig) -> None:
    with pytest.raises(ValidationError, match="observation_dim and action_dim are 0"):
        RLPolicyParams.model_validate(rl_params(policy="walk.onnx"))


def test_a_missing_policy_file_fails_to_configure(rig: Rig) -> None:
    rig.manager.load_controller(
        NAME, TYPE, rl_params(observation_dim=10, action_dim=N, policy="/nonexistent/walk.onnx"))
    assert rig.manager.configure_controller(NAME) is ReturnType.ERROR
    assert rig.manager.switch_controller(activate=[NAME]).ok is False


# ------------------------------------------------------------------- imu
def test_subscribes_to_the_default_imu_topic(rig: Rig) -> None:
    controller = add_rl(rig)
    assert controller.imu.read() is None
    imu = Imu(Header(1.5), np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.1, 0.2, 0.3]))
    rig.bus.publisher("/imu/data").publish(imu)
    assert controller.imu.read() is imu


def test_subscribes_to_a_configured_imu_topic(rig: Rig) -> None:
    controller = add_rl(rig, imu_topic="/base/imu")
    rig.bus.publisher("/imu/data").publish(Imu())
    assert controller.imu.read() is None
    imu = Imu(Header(2.0))
    rig.bus.publisher("/base/imu").publish(imu)
    assert controller.imu.read() is imu


def test_the_newest_imu_message_wins(rig: Rig) -> None:
    controller = add_rl(rig)
    pub = rig.bus.publisher("/imu/data")
    for k in range(5):
        pub.publish(Imu(Header(float(k))))
    newest = controller.imu.read()
    assert newest is not None and newest.header.stamp == 4.0


# --------------------------------------------------------------------- params
def test_params_names_types_and_defaults_match_the_seed() -> None:
    fields = RLPolicyParams.model_fields
    for name in ("default_joint_position", "action_scale", "stiffness", "damping"):
        assert fields[name].is_required(), name
        assert fields[name].annotation == list[float], name
    assert fields["joints"].is_required()
    assert fields["observation_dim"].annotation is int
    assert fields["observation_dim"].default == 0
    assert fields["action_dim"].annotation is int
    assert fields["action_dim"].default == 0
    assert fields["imu_topic"].annotation is str
    assert fields["imu_topic"].default == "/imu/data"
    assert set(fields) == {
        "joints", "default_joint_position", "action_scale", "stiffness", "damping",
        "observation_dim", "action_dim", "imu_topic", "policy", "inputs", "base_state_topic",
        "velocity_command_topic",
    }
    assert fields["policy"].default is None  # bar additions are optional


@pytest.mark.parametrize("action_dim", [1, N - 1, N + 1])
def test_params_reject_an_action_dim_that_is_neither_zero_nor_the_joint_count(
    action_dim: int,
) -> None:
    with pytest.raises(ValidationError, match=f"action_dim is {action_dim}; joints has {N}"):
        RLPolicyParams.model_validate(rl_params(observation_dim=10, action_dim=action_dim))


def test_params_accept_action_dim_equal_to_the_joint_count() -> None:
    params = RLPolicyParams.model_validate(
        rl_params(observation_dim=30, action_dim=N, policy="walk.onnx"))
    assert params.action_dim == N


def test_params_reject_only_one_of_the_dims_being_zero() -> None:
    with pytest.raises(ValidationError, match="both be 0"):
        RLPolicyParams.model_validate(rl_params(observation_dim=10))


@pytest.mark.parametrize("key", ["default_joint_position", "action_scale", "stiffness", "damping"])
def test_params_reject_per_joint_vectors_of_the_wrong_length(key: str) -> None:
    with pytest.raises(ValidationError, match=f"{key} has 3 values; joints has 4"):
        RLPolicyParams.model_validate(rl_params(**{key: [0.0, 0.0, 0.0]}))


@pytest.mark.parametrize("key", ["stiffness", "damping"])
def test_params_reject_negative_gains(key: str) -> None:
    with pytest.raises(ValidationError, match=f"{key} values must be >= 0"):
        RLPolicyParams.model_validate(rl_params(**{key: [1.0, -1.0, 1.0, 1.0]}))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
@pytest.mark.parametrize("key", ["default_joint_position", "action_scale", "stiffness", "damping"])
def test_params_refuse_non_finite_values(key: str, bad: float) -> None:
    values = list(rl_params()[key])
    values[2] = bad
    with pytest.raises(ValidationError, match="finite"):
        RLPolicyParams.model_validate(rl_params(**{key: values}))


def test_params_forbid_unknown_keys() -> None:
    with pytest.raises(ValidationError, match="policy_path"):
        RLPolicyParams.model_validate(rl_params(policy_path="walk.onnx"))


def test_loading_with_a_wrong_action_dim_fails_naming_it(rig: Rig) -> None:
    with pytest.raises(ControllerLoadError, match="action_dim"):
        rig.manager.load_controller(NAME, TYPE, rl_params(observation_dim=3, action_dim=3))
