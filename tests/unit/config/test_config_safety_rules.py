"""``bar validate`` refuses robot files that can make the robot stiff without intent.

Each case is the shipped bar_lite with one edit, checked in-process through
:func:`bar.validation.validate_path` (what ``bar validate`` and every run guard call):
each must be one located error at the edited line.
"""

from __future__ import annotations

import sys
import uuid
from pathlib import Path

import pytest

from bar.control import ENTRY_POINT_GROUP
from bar.validation import validate_path

from .helpers import BAR_LITE, edit, line_of

ROOT = BAR_LITE.parents[1]
CAN = ROOT / "configs" / "bar_lite_can.yaml"


def robot_copy(directory: Path, text: str, source: Path = BAR_LITE) -> Path:
    """``text`` as a robot file in ``directory``, with the models, policies and chart it names."""
    for entry in source.parent.iterdir():
        if entry.is_dir() or entry.suffix == ".onnx":
            (directory / entry.name).symlink_to(entry)
    (directory.parent / "statecharts").mkdir(exist_ok=True)
    chart = directory.parent / "statecharts" / "mode_manager.yaml"
    if not chart.exists():
        chart.symlink_to(ROOT / "statecharts" / "mode_manager.yaml")
    path = directory / "robot.yaml"
    path.write_text(text)
    return path


@pytest.fixture
def robot_dir(tmp_path: Path) -> Path:
    d = tmp_path / "configs"
    d.mkdir()
    return d


NUMBERS = [
    ("tick_rate_hz", "\nmode_manager:\n  tick_rate_hz: 1e-9\n", "tick_rate_hz: 1e-9",
     "at least 1"),
    ("joy_lost_timeout", "\nmode_manager:\n  joy: {lost_timeout_s: .inf}\n", "lost_timeout_s",
     "finite"),
    ("joy_lost_timeout_dotted", "\nmode_manager:\n  joy.lost_timeout_s: .inf\n",
     "joy.lost_timeout_s", "finite"),
    ("bool_as_number", "\nmode_manager:\n  tick_rate_hz: true\n", "tick_rate_hz: true",
     "expected a number"),
    ("string_as_number", "\nmode_manager:\n  tick_rate_hz: '50'\n", "tick_rate_hz: '50'",
     "expected a number"),
    ("nan", "\nsafety:\n  state_timeout_ms: .nan\n", "state_timeout_ms", "finite"),
    ("safety_huge", "\nsafety:\n  publish_rate_hz: 1e300\n", "publish_rate_hz", "at most"),
]


@pytest.mark.parametrize(("appended", "marker", "message"), [c[1:] for c in NUMBERS],
                         ids=[c[0] for c in NUMBERS])
def test_meaningless_numbers_are_located_errors(
    robot_dir: Path, appended: str, marker: str, message: str
) -> None:
    text = BAR_LITE.read_text() + appended
    path = robot_copy(robot_dir, text)
    report = validate_path(path)
    assert len(report.problems) == 1, [str(p) for p in report.problems]
    problem = report.problems[0]
    assert message in problem.message
    assert problem.location is not None and problem.location.line == line_of(text, marker)
    assert problem.path.endswith(marker.split(":")[0].split(" ")[0].replace("{", ""))


@pytest.mark.parametrize(("old", "new", "message"), [
    ("update_rate: 500", "update_rate: 1e-9", "at least 1"),
    ("listen: [tcp/127.0.0.1:7448]", "listen: [tcp/127.0.0.1:99999]", "port 99999"),
    ("model: models/bar_lite.xml   # relative to this file",
     "model: models/bar_lite.xml\n  timestep: 1.0e-300", "at least 1e-05"),
])
def test_bar_lite_numbers_out_of_range_are_refused(
    robot_dir: Path, old: str, new: str, message: str
) -> None:
    text = edit(BAR_LITE.read_text(), old, new)
    report = validate_path(robot_copy(robot_dir, text))
    assert [message in p.message for p in report.problems] == [True], [
        str(p) for p in report.problems]


@pytest.mark.parametrize(("old", "new", "message"), [
    ("reply_timeout_ms: 30", "reply_timeout_ms: 1e8", "at most 1000"),
    ("gear_ratio: 1.5", "gear_ratio: 1e-300", "at least 0.01"),
])
def test_can_hardware_numbers_out_of_range_are_refused(
    robot_dir: Path, old: str, new: str, message: str
) -> None:
    text = CAN.read_text().replace(old, new, 1)
    report = validate_path(robot_copy(robot_dir, text, CAN))
    assert [message in p.message for p in report.problems] == [True], [
        str(p) for p in report.problems]
    problem = report.problems[0]
    assert problem.location is not None and problem.location.line == line_of(text, new)


def test_a_stiff_startup_controller_is_refused(robot_dir: Path) -> None:
    text = edit(BAR_LITE.read_text(), "controller_manager:\n  update_rate: 500\n",
                "controller_manager:\n  update_rate: 500\n  startup_controllers: "
                "[joint_state_broadcaster, standby_controller]\n")
    report = validate_path(robot_copy(robot_dir, text))
    assert [(p.path, p.location.line if p.location else 0) for p in report.problems] == [
        ("controller_manager.startup_controllers[1]", line_of(text, "startup_controllers"))]
    assert "standby controller" in report.problems[0].message


@pytest.mark.parametrize("topic", ["/standby_controller/state", "/safety_status",
                                   "/lite/joint_states"])
def test_a_bridged_subscription_on_an_internal_topic_is_refused(
    robot_dir: Path, topic: str
) -> None:
    text = edit(BAR_LITE.read_text(), "  listen: [tcp/127.0.0.1:7448]\n",
                "  listen: [tcp/127.0.0.1:7448]\n  publish: [/control_mode]\n"
                f"  subscribe: [/joy, {topic}]\n")
    report = validate_path(robot_copy(robot_dir, text))
    assert [p.path for p in report.problems] == ["transport.subscribe[1]"], [
        str(p) for p in report.problems]
    assert "forge" in report.problems[0].message


# ---------------------------------------------------------- third-party kinds
PLUGIN = '''
from pydantic import Field

from bar.control import ControllerInterface, ControllerKind, ReturnType, all_command_interfaces
from bar.controllers.params import ControllerParams


class GentleParams(ControllerParams):
    damping: list[float] = Field(default_factory=list)


class GentleDamper(ControllerInterface):
    """A soft third-party controller: zero stiffness, zero torque."""

    Params = GentleParams
    kind = ControllerKind.SOFT

    def command_interface_configuration(self):
        return all_command_interfaces(self.params.joints)

    def update(self, time, period):
        self.command[:] = 0.0
        return ReturnType.OK


class Grabber(GentleDamper):
    """The same plugin declaring itself stiff."""

    kind = ControllerKind.STIFF
'''


def install(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A real distribution (dist-info with entry points) on sys.path, as pip leaves it."""
    module = f"acme_gentle_{uuid.uuid4().hex[:8]}"
    (root / f"{module}.py").write_text(PLUGIN)
    dist = root / "acme_gentle-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-gentle\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text(
        f"[{ENTRY_POINT_GROUP}]\nacme/GentleDamper = {module}:GentleDamper\n"
        f"acme/Grabber = {module}:Grabber\n")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.delitem(sys.modules, module, raising=False)


def test_a_third_party_soft_controller_passes_the_safety_edge_checks(
    tmp_path: Path, robot_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install(tmp_path, monkeypatch)
    text = edit(BAR_LITE.read_text(), "type: bar/DampingController", "type: acme/GentleDamper")
    report = validate_path(robot_copy(robot_dir, text))
    assert report.problems == [], [str(p) for p in report.problems]


def test_a_third_party_stiff_controller_bound_to_error_state_is_refused(
    tmp_path: Path, robot_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    install(tmp_path, monkeypatch)
    text = edit(BAR_LITE.read_text(), "type: bar/DampingController", "type: acme/Grabber")
    report = validate_path(robot_copy(robot_dir, text))
    messages = [p.message for p in report.problems]
    assert any("error_state damping is bound to a stiff controller" in m for m in messages), (
        messages)
    assert all(p.location is not None for p in report.problems)


def test_a_stiff_type_under_the_default_startup_name_is_refused_twice(robot_dir: Path) -> None:
    """zero_torque_controller made a policy: the startup set and the chart's initial state."""
    text = edit(BAR_LITE.read_text(), "type: bar/ZeroTorqueController",
                "type: bar/RemotePolicyController")
    report = validate_path(robot_copy(robot_dir, text))
    by_path = {p.path: p.message for p in report.problems}
    assert "robot would be stiff from the first tick" in by_path[
        "controller_manager.controllers.zero_torque_controller.type"]
    assert by_path["statechart.initial"].startswith(
        "initial zero_torque is bound to a stiff controller: zero_torque_controller is a "
        "policy controller")
    assert all(p.location is not None for p in report.problems)
