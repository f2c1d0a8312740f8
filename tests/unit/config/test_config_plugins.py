"""Third-party controller types are checked like bar's, and a broken one cannot crash a check."""

from __future__ import annotations

from bar.config import check_file
from bar.control import ControllerInterface, ReturnType
from bar.controllers import default_registry
from bar.controllers.params import ControllerParams

from .helpers import SMALL_ROBOT, only_problem

CONTROLLERS = "controller_manager.controllers"


class WaveParams(ControllerParams):
    """Parameters of ``acme/Wave``."""

    pose_fields = ("pose",)
    per_joint = ("pose",)
    pose: list[float]


class Wave(ControllerInterface):
    """A well-behaved plugin with a pose parameter."""

    Params = WaveParams

    def command_interface_configuration(self) -> list[str]:
        return [f"{j}/position" for j in self.params.joints]

    def update(self, time: float, period: float) -> ReturnType:
        return ReturnType.OK


class Exploding(Wave):
    """A plugin that raises when it is created."""

    def __init__(self, *args, **kwargs) -> None:
        raise RuntimeError("no hardware found")


class ClaimsElsewhere(Wave):
    """A plugin that claims a joint it was not given."""

    def command_interface_configuration(self) -> list[str]:
        return ["tail/position"]


def registry():
    reg = default_registry()
    reg.register("acme/Wave", Wave)
    reg.register("acme/Exploding", Exploding)
    reg.register("acme/ClaimsElsewhere", ClaimsElsewhere)
    return reg


def with_plugin(type_name: str, pose: str = "[0.0, 1.0]") -> str:
    return SMALL_ROBOT + (
        "    wave_controller:\n"
        f"      type: {type_name}\n"
        f"      params: {{joints: [hip, knee], pose: {pose}}}\n"
    )


def test_plugin_parameters_are_checked_against_the_joint_limits(write):
    path = write(with_plugin("acme/Wave", "[0.0, 3.0]"))
    _, problems = check_file(path, registry())
    assert [(p.location.line, p.path, p.message) for p in problems] == [
        (15, f"{CONTROLLERS}.wave_controller.params.pose[1]",
         "pose[1] = 3.0 rad for knee is outside its position limits [0.0, 2.0]")
    ]


def test_plugin_that_raises_when_created_is_a_problem_not_a_crash(write):
    path = write(with_plugin("acme/Exploding"))
    _, problems = check_file(path, registry())
    assert [(p.location.line, p.path, p.message) for p in problems] == [
        (13, f"{CONTROLLERS}.wave_controller",
         "controller wave_controller could not be created: no hardware found")
    ]


def test_plugin_claiming_a_joint_outside_the_robot_is_refused(write):
    path = write(with_plugin("acme/ClaimsElsewhere"))
    _, problems = check_file(path, registry())
    assert [(p.location.line, p.message) for p in problems] == [
        (13, "claims tail/position, but 'tail' is not a joint of the robot")
    ]


def test_plugin_type_unknown_to_the_default_registry_names_the_known_types(write):
    problem = only_problem(write(with_plugin("acme/Wave")))
    assert problem.path == f"{CONTROLLERS}.wave_controller.type"
    assert problem.message.startswith("unknown controller type 'acme/Wave'")
    assert "bar/StandbyController" in problem.message
