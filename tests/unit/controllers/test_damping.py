"""bar/DampingController against the seed: hold the captured position with zero stiffness."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from bar.control import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY, ControllerLoadError
from bar.controllers import DampingController, DampingParams

from .conftest import JOINTS, N, Rig

NAME = "damping_controller"
TYPE = "bar/DampingController"
DAMPING_VALUES = [3.0, 1.5, 1.0, 0.5]


def add_damping(rig: Rig, **params: Any) -> DampingController:
    controller = rig.add(NAME, TYPE, {"joints": list(JOINTS), **params})
    assert isinstance(controller, DampingController)
    return controller


def expected_row(position: list[float], damping: list[float]) -> np.ndarray:
    row = np.zeros((N, 5))
    row[:, POSITION] = position
    row[:, DAMPING] = damping
    return row


def test_type_name_resolves_to_damping_controller(rig: Rig) -> None:
    assert isinstance(add_damping(rig), DampingController)


def test_claims_all_five_interfaces_of_every_joint(rig: Rig) -> None:
    add_damping(rig)
    (info,) = rig.manager.list_controllers()
    assert len(info.required_command_interfaces) == 5 * N
    assert {name.rsplit("/", 1)[0] for name in info.required_command_interfaces} == set(JOINTS)


def test_writes_captured_position_zero_velocity_effort_stiffness_and_per_joint_damping(
    rig: Rig,
) -> None:
    add_damping(rig, damping=DAMPING_VALUES)
    q = [0.3, -0.2, 1.1, 0.9]
    rig.set_state(position=q, velocity=[1.0, -1.0, 2.0, 0.5], effort=[4.0, 3.0, 2.0, 1.0])
    rig.switch(activate=[NAME])
    rig.step()
    np.testing.assert_allclose(rig.commands, expected_row(q, DAMPING_VALUES))
    assert not rig.commands[:, [VELOCITY, EFFORT, STIFFNESS]].any()


def test_position_stays_at_the_value_captured_on_activation_while_the_robot_moves(
    rig: Rig,
) -> None:
    add_damping(rig, damping=DAMPING_VALUES)
    captured = [0.3, -0.2, 1.1, 0.9]
    rig.set_state(position=captured)
    rig.switch(activate=[NAME])
    for k in range(1, 6):
        rig.set_state(position=[0.1 * k] * N)  # the robot sinks; the target does not follow
        rig.step()
        np.testing.assert_allclose(rig.commands[:, POSITION], captured)


def test_reactivation_recaptures_the_current_position(rig: Rig) -> None:
    controller = add_damping(rig)
    first, second = [0.3, -0.2, 1.1, 0.9], [-0.5, 0.7, 0.0, 2.0]
    rig.set_state(position=first)
    rig.switch(activate=[NAME])
    rig.step()
    np.testing.assert_allclose(rig.commands[:, POSITION], first)

    rig.switch(deactivate=[NAME])
    rig.set_state(position=second)
    rig.switch(activate=[NAME])
    rig.step()
    np.testing.assert_allclose(rig.commands[:, POSITION], second)
    np.testing.assert_allclose(controller.captured_position, second)


def test_empty_damping_uses_the_default_damping_scalar_of_one_for_every_joint(rig: Rig) -> None:
    add_damping(rig)
    rig.set_state(position=[0.1, 0.2, 0.3, 0.4])
    rig.switch(activate=[NAME])
    rig.step()
    np.testing.assert_allclose(rig.commands, expected_row([0.1, 0.2, 0.3, 0.4], [1.0] * N))


def test_empty_damping_uses_the_configured_damping_scalar(rig: Rig) -> None:
    add_damping(rig, damping_scalar=2.5)
    rig.switch(activate=[NAME])
    rig.step()
    np.testing.assert_allclose(rig.commands[:, DAMPING], [2.5] * N)


def test_per_joint_damping_wins_over_damping_scalar(rig: Rig) -> None:
    add_damping(rig, damping=DAMPING_VALUES, damping_scalar=9.0)
    rig.switch(activate=[NAME])
    rig.step()
    np.testing.assert_allclose(rig.commands[:, DAMPING], DAMPING_VALUES)


def test_writes_the_same_command_every_tick(rig: Rig) -> None:
    add_damping(rig, damping=DAMPING_VALUES)
    rig.set_state(position=[0.3, -0.2, 1.1, 0.9])
    rig.switch(activate=[NAME])
    rig.step()
    first = rig.commands.copy()
    for _ in range(3):
        rig.commands[:] = 9.0
        rig.step()
        np.testing.assert_array_equal(rig.commands, first)


# --------------------------------------------------------------------- params
def test_params_names_types_and_defaults_match_the_seed() -> None:
    fields = DampingParams.model_fields
    assert set(fields) == {"joints", "damping", "damping_scalar"}
    assert fields["joints"].is_required()
    assert fields["damping"].annotation == list[float]
    assert fields["damping"].get_default(call_default_factory=True) == []
    assert fields["damping_scalar"].annotation is float
    assert fields["damping_scalar"].default == 1.0


def test_params_reject_damping_of_the_wrong_length() -> None:
    with pytest.raises(ValidationError, match="damping has 3 values; joints has 4"):
        DampingParams(joints=list(JOINTS), damping=[1.0, 1.0, 1.0])


def test_params_reject_negative_damping() -> None:
    with pytest.raises(ValidationError, match=r"damping\[2\] is -1.0"):
        DampingParams(joints=list(JOINTS), damping=[1.0, 1.0, -1.0, 1.0])


def test_params_reject_a_negative_damping_scalar() -> None:
    with pytest.raises(ValidationError, match="damping_scalar"):
        DampingParams(joints=list(JOINTS), damping_scalar=-0.1)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_params_refuse_non_finite_values(bad: float) -> None:
    with pytest.raises(ValidationError, match="finite"):
        DampingParams(joints=list(JOINTS), damping=[1.0, bad, 1.0, 1.0])
    with pytest.raises(ValidationError, match="finite"):
        DampingParams(joints=list(JOINTS), damping_scalar=bad)


def test_params_forbid_unknown_keys() -> None:
    with pytest.raises(ValidationError, match="damping_value"):
        DampingParams.model_validate({"joints": list(JOINTS), "damping_value": [1.0] * N})


def test_loading_with_wrong_length_damping_fails_and_names_the_parameter(rig: Rig) -> None:
    with pytest.raises(ControllerLoadError, match="damping has 2 values"):
        rig.manager.load_controller(NAME, TYPE, {"joints": list(JOINTS), "damping": [1, 2]})
