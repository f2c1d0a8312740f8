"""ControllerManager: loading, configuring and listing controllers."""

from __future__ import annotations

import pytest
from control_rig import JOINTS, add, states_of
from failing_controllers import RecordingController, RecordingParams

from bar.control import (
    ControllerInfo,
    ControllerLoadError,
    ControllerManager,
    LifecycleState,
    ReturnType,
    all_command_interfaces,
    all_state_interfaces,
)
from bar.controllers import DampingParams

# --------------------------------------------------------------------------- loading


def test_loaded_controller_is_unconfigured_with_validated_params(cm: ControllerManager) -> None:
    ctrl = cm.load_controller("damping", "bar/DampingController", {"joints": ["j0", "j1"]})
    assert ctrl.lifecycle_state is LifecycleState.UNCONFIGURED
    assert isinstance(ctrl.params, DampingParams)
    assert ctrl.params.damping_scalar == 1.0  # the seed's default
    assert cm.controller("damping") is ctrl
    assert ctrl.name == "damping"
    assert ctrl.context.robot_joints == JOINTS
    assert ctrl.context.update_rate == 500.0


def test_load_accepts_an_already_validated_params_model(cm: ControllerManager) -> None:
    params = RecordingParams(joints=["j3"], value=2.0)
    ctrl = cm.load_controller("rec", "test/Recording", params)
    assert ctrl.params is params


def test_unknown_type_names_the_closest_known_type(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError) as info:
        cm.load_controller("damping", "bar/DampingControler", {"joints": ["j0"]})
    message = str(info.value)
    assert message.startswith("damping: ")
    assert "did you mean 'bar/DampingController'?" in message
    assert "bar/ZeroTorqueController" in message  # the known types are listed
    assert "damping" not in states_of(cm)


def test_duplicate_name_is_refused_and_the_first_controller_kept(cm: ControllerManager) -> None:
    first = add(cm, "rec")
    with pytest.raises(ControllerLoadError, match="'rec' is already loaded"):
        cm.load_controller("rec", "bar/ZeroTorqueController", {"joints": ["j0"]})
    assert cm.controller("rec") is first
    assert [c.name for c in cm.list_controllers()] == ["rec"]


def test_fallback_listing_itself_is_refused(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError, match="rec: fallback_controllers may not list itself"):
        cm.load_controller("rec", "test/Recording", {"joints": ["j0"]}, ["other", "rec"])
    assert cm.list_controllers() == []


@pytest.mark.parametrize(
    ("params", "mentions"),
    [
        ({}, "joints"),  # required
        ({"joints": []}, "joints"),  # at least one
        ({"joints": ["j0"], "damping_scalar": -1.0}, "damping_scalar"),
        ({"joints": ["j0"], "dampnig_scalar": 1.0}, "dampnig_scalar"),  # extra="forbid"
        ({"joints": ["j0", "j1"], "damping": [1.0]}, "damping has 1 values; joints has 2"),
        ({"joints": ["j0"], "damping_scalar": float("nan")}, "damping_scalar"),
    ],
)
def test_bad_params_are_refused_naming_the_parameter(
    cm: ControllerManager, params: dict[str, object], mentions: str
) -> None:
    with pytest.raises(ControllerLoadError) as info:
        cm.load_controller("damping", "bar/DampingController", params)
    assert str(info.value).startswith("damping: invalid parameters")
    assert mentions in str(info.value)
    assert cm.list_controllers() == []


def test_claim_of_an_unknown_joint_is_refused_naming_the_joint(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError) as info:
        cm.load_controller("rec", "test/Recording", {"joints": ["j0", "elbow"]})
    assert "rec: elbow/position: joint 'elbow' is not a joint of the robot" in str(info.value)
    assert cm.list_controllers() == []


def test_state_claim_of_an_unknown_joint_is_refused(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError, match="'wrist' is not a joint"):
        cm.load_controller("jsb", "bar/JointStateBroadcaster", {"joints": ["wrist"]})


def test_a_controller_whose_constructor_raises_is_a_load_error(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError) as info:
        cm.load_controller("boom", "test/RaisingInit", {"joints": ["j0"]})
    assert "boom" in str(info.value)
    assert "init exploded" in str(info.value)
    assert cm.list_controllers() == []


def test_a_controller_whose_claim_raises_is_a_load_error(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError) as info:
        cm.load_controller("boom", "test/RaisingClaim", {"joints": ["j0"]})
    assert "claim exploded" in str(info.value)
    assert cm.list_controllers() == []


def test_a_failed_load_leaves_the_name_free(cm: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError):
        cm.load_controller("rec", "test/Recording", {"joints": ["nope"]})
    add(cm, "rec")
    assert states_of(cm) == {"rec": "inactive"}


def test_a_fallback_need_not_be_loaded_yet_when_the_primary_is(cm: ControllerManager) -> None:
    # Like ros2_control: fallbacks are checked when the primary is activated.
    add(cm, "primary", fallbacks=["damping"])
    add(cm, "damping", "bar/DampingController")
    assert cm.list_controllers()[0].fallback_controllers == ("damping",)


# ------------------------------------------------------------------------- configure


def test_configure_runs_on_configure_and_makes_the_controller_inactive(
    cm: ControllerManager,
) -> None:
    ctrl = add(cm, "rec", configure=False)
    assert cm.configure_controller("rec") is ReturnType.OK
    assert ctrl.lifecycle_state is LifecycleState.INACTIVE
    assert isinstance(ctrl, RecordingController)
    assert ctrl.calls == ["on_configure"]


def test_configure_of_an_inactive_controller_cleans_up_then_configures(
    cm: ControllerManager,
) -> None:
    # ros2_control's configure_controller on an inactive controller: on_cleanup, on_configure.
    ctrl = add(cm, "rec")
    assert cm.configure_controller("rec") is ReturnType.OK
    assert ctrl.calls == ["on_configure", "on_cleanup", "on_configure"]  # type: ignore[attr-defined]
    assert ctrl.lifecycle_state is LifecycleState.INACTIVE
    assert cm.switch_controller(activate=["rec"]).ok


def test_configure_of_an_inactive_controller_whose_cleanup_fails_is_an_error(
    cm: ControllerManager,
) -> None:
    ctrl = add(cm, "sticky", "test/FailedCleanup")
    assert cm.configure_controller("sticky") is ReturnType.ERROR
    assert ctrl.calls == ["on_configure", "on_cleanup"]  # type: ignore[attr-defined]
    assert ctrl.lifecycle_state is LifecycleState.INACTIVE


def test_configure_of_an_active_controller_is_refused(cm: ControllerManager) -> None:
    ctrl = add(cm, "rec")
    assert cm.switch_controller(activate=["rec"]).ok
    assert cm.configure_controller("rec") is ReturnType.ERROR
    assert ctrl.calls == ["on_configure", "on_activate"]  # type: ignore[attr-defined]
    assert ctrl.lifecycle_state is LifecycleState.ACTIVE


def test_configure_of_an_unknown_controller_is_an_error(cm: ControllerManager) -> None:
    assert cm.configure_controller("ghost") is ReturnType.ERROR


@pytest.mark.parametrize("type_name", ["test/FailedConfigure", "test/RaisingConfigure"])
def test_failed_configure_leaves_the_controller_unconfigured(
    cm: ControllerManager, type_name: str
) -> None:
    ctrl = add(cm, "bad", type_name, configure=False)
    assert cm.configure_controller("bad") is ReturnType.ERROR
    assert ctrl.lifecycle_state is LifecycleState.UNCONFIGURED
    result = cm.switch_controller(activate=["bad"])
    assert not result.ok
    assert "unconfigured" in result.message


# ---------------------------------------------------------------------------- listing


def test_list_controllers_tells_name_type_state_rate_interfaces_and_fallbacks(
    cm: ControllerManager,
) -> None:
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "zero", "bar/ZeroTorqueController", update_rate=250)
    add(cm, "part", configure=False, joints=["j1"], interfaces=["position", "damping"],
        fallbacks=["zero"])
    assert cm.switch_controller(activate=["zero", "jsb"]).ok

    infos = {info.name: info for info in cm.list_controllers()}
    assert list(infos) == ["jsb", "zero", "part"]  # load order
    assert infos["jsb"] == ControllerInfo(
        name="jsb",
        type="bar/JointStateBroadcaster",
        state=LifecycleState.ACTIVE,
        update_rate=500.0,
        claimed_interfaces=(),
        required_command_interfaces=(),
        required_state_interfaces=tuple(all_state_interfaces(JOINTS)),
        fallback_controllers=(),
    )
    assert infos["zero"].state is LifecycleState.ACTIVE
    assert infos["zero"].update_rate == 250.0
    assert infos["zero"].claimed_interfaces == tuple(all_command_interfaces(JOINTS))
    assert infos["zero"].required_command_interfaces == tuple(all_command_interfaces(JOINTS))
    assert infos["part"].state is LifecycleState.UNCONFIGURED
    assert infos["part"].type == "test/Recording"
    assert infos["part"].update_rate == 500.0
    assert infos["part"].claimed_interfaces == (), "claimed only while active"
    assert infos["part"].required_command_interfaces == ("j1/position", "j1/damping")
    assert infos["part"].required_state_interfaces == tuple(all_state_interfaces(["j1"]))
    assert infos["part"].fallback_controllers == ("zero",)


def test_claimed_interfaces_follow_activation_and_deactivation(cm: ControllerManager) -> None:
    add(cm, "legs", joints=["j0"], interfaces=["stiffness"])

    def claimed() -> tuple[str, ...]:
        return cm.list_controllers()[0].claimed_interfaces

    assert claimed() == ()
    assert cm.switch_controller(activate=["legs"]).ok
    assert claimed() == ("j0/stiffness",)
    assert cm.switch_controller(deactivate=["legs"]).ok
    assert claimed() == ()
    assert cm.list_controllers()[0].required_command_interfaces == ("j0/stiffness",)


def test_holds_commands_tells_mode_controllers_from_broadcasters(cm: ControllerManager) -> None:
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "zero", "bar/ZeroTorqueController")
    assert not cm.holds_commands("jsb")
    assert cm.holds_commands("zero")


def test_active_controllers_are_listed_in_load_order(cm: ControllerManager) -> None:
    add(cm, "a", joints=["j0"])
    add(cm, "b", joints=["j1"])
    add(cm, "c", joints=["j2"])
    assert cm.switch_controller(activate=["c", "a"]).ok
    assert cm.switch_controller(activate=["b"]).ok
    assert cm.active_controllers() == ["a", "b", "c"]


def test_controller_lookup_of_an_unknown_name_raises_key_error(cm: ControllerManager) -> None:
    with pytest.raises(KeyError):
        cm.controller("ghost")
