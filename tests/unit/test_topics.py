"""bar/topics.py is the one home of topic names: each declared once, used everywhere."""

from __future__ import annotations

import ast
from pathlib import Path

from bar import topics
from bar.hardware import MockHardware, MockHardwareSpec
from bar.msgs import ControlMode
from bar.qos import Durability, reliable
from bar.runtime import ControlLoop, build_stack
from bar.transport.codec import MESSAGE_TYPES
from bar.transport.topics import KNOWN_TOPIC_TYPES, topic_types
from bar.validation import load_validated

ROOT = Path(__file__).resolve().parents[2]
BAR = ROOT / "bar"


def _string_constants(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every string constant in ``path``, docstrings left out."""
    tree = ast.parse(path.read_text(), str(path))
    docstrings = {
        id(node.body[0].value) for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
        and node.body and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in docstrings]


def test_no_module_but_topics_spells_a_topic_or_service_name() -> None:
    names = {t.name for t in (*topics.TOPICS, *topics.RECORDING_ONLY)} | {
        topics.MODE_TRIGGER_PREFIX, topics.CONTROLLER_MANAGER_NAMESPACE}
    found = [f"{path.relative_to(ROOT)}:{line}: {text!r}"
             for path in sorted(BAR.rglob("*.py")) if path != BAR / "topics.py"
             for line, text in _string_constants(path) if text in names]
    assert found == []


def test_every_topic_is_declared_once() -> None:
    names = [t.name for t in topics.TOPICS]
    assert len(names) == len(set(names))
    assert topics.JOINT_COMMANDS.name not in names  # a recording's name, not a bus topic


def test_per_controller_topics_resolve_under_the_controllers_name() -> None:
    assert topics.CONTROLLER_COMMAND.of("arm").name == "/arm/command"
    assert topics.CONTROLLER_COMMAND.private == "~/command"
    assert topics.REMOTE_POLICY_COMMAND.name == "/remote_policy_controller/command"
    assert topics.STANDBY_STATE.qos == topics.CONTROLLER_STATE.qos
    assert topics.mode_trigger("damp") == "/bar/mode/damp"


def test_the_bridges_type_table_is_the_declared_topics_the_codec_carries() -> None:
    assert {t.name: t.type for t in topics.TOPICS
                                 if t.type in MESSAGE_TYPES} == KNOWN_TOPIC_TYPES
    assert set(KNOWN_TOPIC_TYPES) >= {*topics.STACK_PUBLISHES, *topics.STACK_SUBSCRIBES}
    assert topic_types([topics.CONTROL_MODE.name]) == {"/control_mode": "ControlMode"}
    # Every declared type is a message bar has: the codec's, or the base state's class.
    assert {t.type for t in topics.TOPICS} - set(MESSAGE_TYPES) == {"DiagnosticArray",
                                                                    "BaseState"}


def test_control_mode_has_one_qos_so_a_late_reader_gets_the_newest_mode() -> None:
    """The loop's failure report and the mode manager's telemetry latch alike (issue 10)."""
    assert topics.CONTROL_MODE.qos.durability is Durability.TRANSIENT_LOCAL
    validated = load_validated(ROOT / "configs/bar_lite.yaml")
    robot = validated.loaded.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names, [j.effort_limit for j in robot.joints])
    stack = build_stack(validated.loaded, hardware=hw, chart=validated.chart)
    loop = ControlLoop(stack)
    heard: list[ControlMode] = []  # a volatile reader, as a runner is (telemetry needs one)
    stack.bus.subscribe(topics.CONTROL_MODE.name, heard.append, reliable(1))
    loop.start()
    for _ in range(25):  # past two 50 Hz mode-manager periods at 500 Hz
        loop.tick()
    assert len(heard) >= 2
    newest = stack.bus.latest(topics.CONTROL_MODE.name)
    assert newest is heard[-1]
    assert newest.state == stack.mode_manager.state
    late: list[ControlMode] = []
    stack.bus.subscribe(topics.CONTROL_MODE.name, late.append, topics.CONTROL_MODE.qos)
    assert late == [newest]
