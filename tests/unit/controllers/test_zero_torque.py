"""bar/ZeroTorqueController against the seed: claims all five interfaces, writes 0 to each."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from bar.control import COMMAND_INTERFACES, ControllerLoadError, LifecycleState
from bar.controllers import ZeroTorqueController, ZeroTorqueParams

from .conftest import JOINTS, N, Rig

NAME = "zero_torque_controller"
TYPE = "bar/ZeroTorqueController"


def add_zero_torque(rig: Rig) -> ZeroTorqueController:
    controller = rig.add(NAME, TYPE, {"joints": list(JOINTS)})
    assert isinstance(controller, ZeroTorqueController)
    return controller


def test_type_name_resolves_to_zero_torque_controller(rig: Rig) -> None:
    assert isinstance(add_zero_torque(rig), ZeroTorqueController)


def test_claims_position_velocity_effort_stiffness_damping_of_every_joint(rig: Rig) -> None:
    add_zero_torque(rig)
    (info,) = rig.manager.list_controllers()
    expected = {f"{j}/{i}" for j in JOINTS for i in COMMAND_INTERFACES}
    assert set(info.required_command_interfaces) == expected
    assert len(info.required_command_interfaces) == 5 * N
    assert set(COMMAND_INTERFACES) == {"position", "velocity", "effort", "stiffness", "damping"}


def test_writes_zero_to_all_five_interfaces_every_tick(rig: Rig) -> None:
    add_zero_torque(rig)
    rig.set_state(position=[0.5, -0.4, 1.0, 2.0], velocity=[1, 2, 3, 4], effort=[5, 6, 7, 8])
    rig.switch(activate=[NAME])
    for _ in range(5):
        rig.commands[:] = 7.0  # garbage left in the table must not survive a tick
        rig.step()
        np.testing.assert_array_equal(rig.commands, np.zeros((N, 5)))


def test_writes_zero_after_another_controller_wrote_non_zeros(rig: Rig) -> None:
    add_zero_torque(rig)
    rig.add("damping_controller", "bar/DampingController",
            {"joints": list(JOINTS), "damping": [2.0, 3.0, 4.0, 5.0]})
    rig.set_state(position=[0.5, -0.4, 1.0, 2.0])
    rig.switch(activate=["damping_controller"])
    rig.step()
    assert np.count_nonzero(rig.commands) > 0  # damping wrote positions and gains

    rig.switch(activate=[NAME], deactivate=["damping_controller"])
    rig.step()
    np.testing.assert_array_equal(rig.commands, np.zeros((N, 5)))
    assert rig.manager.active_controllers() == [NAME]


def test_controller_buffer_is_zero_after_update_even_if_it_held_non_zeros(rig: Rig) -> None:
    controller = add_zero_torque(rig)
    rig.switch(activate=[NAME])
    controller.command[:] = 3.0
    rig.step()
    np.testing.assert_array_equal(controller.command, np.zeros((N, 5)))


def test_zero_torque_on_a_subset_of_joints_zeroes_those_joints(rig: Rig) -> None:
    # Non-contiguous joints go through the manager's private-buffer path.
    rig.add(NAME, TYPE, {"joints": [JOINTS[3], JOINTS[1]]})
    rig.switch(activate=[NAME])
    rig.commands[:] = 7.0
    rig.step()
    np.testing.assert_array_equal(rig.commands, np.zeros((N, 5)))
    assert rig.controller(NAME).lifecycle_state is LifecycleState.ACTIVE


# --------------------------------------------------------------------- params
def test_params_have_only_the_required_joints_parameter() -> None:
    fields = ZeroTorqueParams.model_fields
    assert set(fields) == {"joints"}
    assert fields["joints"].is_required()
    assert fields["joints"].annotation == list[str]


def test_params_require_joints() -> None:
    with pytest.raises(ValidationError, match="joints"):
        ZeroTorqueParams.model_validate({})


def test_params_refuse_an_empty_joint_list() -> None:
    with pytest.raises(ValidationError, match="joints"):
        ZeroTorqueParams(joints=[])


def test_params_forbid_unknown_keys() -> None:
    with pytest.raises(ValidationError, match="stiffness"):
        ZeroTorqueParams.model_validate({"joints": list(JOINTS), "stiffness": [0.0] * N})


def test_params_reject_a_joint_listed_twice() -> None:
    with pytest.raises(ValidationError, match="listed twice"):
        ZeroTorqueParams(joints=["knee", "knee"])


def test_loading_with_an_unknown_joint_fails_naming_it(rig: Rig) -> None:
    with pytest.raises(ControllerLoadError, match="ankle"):
        rig.manager.load_controller(NAME, TYPE, {"joints": ["ankle"]})

