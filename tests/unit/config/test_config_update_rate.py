"""A controller's ``update_rate``: read from bar's layout and from a ROS 2 parameter file
(``<controller>: ros__parameters: update_rate``), refused where it does not divide the
manager's rate, and handed to the controller manager."""

from __future__ import annotations

import pytest

from bar.config import LoadedConfig, load_config
from bar.control import ControllerManager
from bar.hardware import MockHardwareSpec
from bar.modes.spec import load_chart
from bar.runtime.stack import build_stack

from .helpers import REPO, SMALL_ROBOT, edit, line_of, only_problem, problems_in

CHART = load_chart(REPO / "statecharts" / "mode_manager.yaml")


def manager_of(loaded: LoadedConfig) -> ControllerManager:
    """The controller manager the runtime builds from ``loaded`` (on mock hardware)."""
    hardware = MockHardwareSpec().create(loaded.robot.joint_limits(), loaded.path.parent)
    return build_stack(loaded, hardware=hardware, chart=CHART).manager

ZERO_ENTRY = "      type: bar/ZeroTorqueController\n"
STANDBY_ROS = "standby_controller:\n  ros__parameters:\n"


def with_rate(rate: str) -> str:
    return edit(SMALL_ROBOT, ZERO_ENTRY, ZERO_ENTRY + f"      update_rate: {rate}\n")


def test_a_dividing_rate_is_accepted_and_reaches_the_manager(write) -> None:
    loaded = load_config(write(with_rate("250")))
    assert loaded.config.controller_manager.controllers["zero_torque_controller"].update_rate == 250
    info = {i.name: i for i in manager_of(loaded).list_controllers()}
    assert info["zero_torque_controller"].update_rate == 250.0


def test_no_rate_means_the_managers(write) -> None:
    assert manager_of(load_config(write(SMALL_ROBOT))).list_controllers()[0].update_rate == 500


@pytest.mark.parametrize(
    ("rate", "message"),
    [
        ("300", "300 Hz does not divide controller_manager.update_rate 500 Hz"),
        ("1000", "1000 Hz is above controller_manager.update_rate 500 Hz"),
        ("333.3", "333.3 Hz does not divide controller_manager.update_rate 500 Hz"),
    ],
)
def test_a_rate_that_does_not_divide_the_managers_is_a_located_error(
    write, rate: str, message: str
) -> None:
    text = with_rate(rate)
    problem = only_problem(write(text))
    assert problem.path == "controller_manager.controllers.zero_torque_controller.update_rate"
    assert problem.location.line == line_of(text, "update_rate:")
    assert problem.message.startswith(message)


@pytest.mark.parametrize("rate", ["-50", ".inf", ".nan"])
def test_a_negative_or_non_finite_rate_is_a_schema_error(write, rate: str) -> None:
    problem = only_problem(write(with_rate(rate)))
    assert problem.path == "controller_manager.controllers.zero_torque_controller.update_rate"


def test_the_rate_is_judged_against_the_managers_own_rate(write) -> None:
    text = edit(with_rate("300"), "controller_manager:\n",
                "controller_manager:\n  update_rate: 600\n")
    loaded = load_config(write(text))
    assert manager_of(loaded).list_controllers()[0].update_rate == 300.0


def test_a_rate_problem_is_reported_beside_other_schema_problems(write) -> None:
    text = edit(with_rate("300"), "stiffness_limit: 50.0", "stiffness_limit: -1")
    paths = {p.path for p in problems_in(write(text))}
    assert "controller_manager.controllers.zero_torque_controller.update_rate" in paths
    assert "robot.stiffness_limit" in paths


# ---------------------------------------------------------------- ROS 2 parameter file


@pytest.fixture
def robot_text(bar_lite_text: str) -> str:
    head = bar_lite_text[: bar_lite_text.index("\ncontroller_manager:")]
    return head + "\ncontroller_manager:\n  ros2_parameters: ctrl.yaml\n"


def test_a_ros_controllers_own_update_rate_parameter_is_its_rate(
    write, robot_text, ros2_text
) -> None:
    write(edit(ros2_text, STANDBY_ROS, STANDBY_ROS + "    update_rate: 100\n"), "ctrl.yaml")
    loaded = load_config(write(robot_text))
    spec = loaded.config.controller_manager.controllers["standby_controller"]
    assert spec.update_rate == 100
    assert "update_rate" not in spec.params, "the manager's parameter, not the controller's"


@pytest.mark.parametrize("through_robot", [False, True], ids=["standalone", "from-robot-file"])
def test_a_bad_ros_rate_points_into_the_ros_file(
    write, robot_text, ros2_text, through_robot: bool
) -> None:
    text = edit(ros2_text, STANDBY_ROS, STANDBY_ROS + "    update_rate: 300\n")
    ros = write(text, "ctrl.yaml")
    robot = write(robot_text)
    problem = only_problem(robot if through_robot else ros)
    assert problem.location.file == str(ros)
    assert problem.location.line == line_of(text, "update_rate: 300")
    assert problem.path == "standby_controller.ros__parameters.update_rate"
    assert problem.message.startswith(
        "300 Hz does not divide controller_manager.update_rate 500 Hz"
    )
