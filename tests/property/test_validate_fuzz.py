"""Random mutations of the shipped robot file and chart through ``validate_path`` in-process.

Whatever the mutation, validate returns located problems or OK — never a traceback, never a
hang — and for the targeted families (a number made non-finite, boolean or huge; a load
guard dropped; the error state retargeted to a stiff state) it is never OK. Each rule is
judged here independently of the validator.
"""

from __future__ import annotations

import io
import math
import shutil
import signal
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from bar.errors import Problem
from bar.validation import validate_path

_YAML = YAML(typ="safe", pure=True)


def load(text: str) -> Any:
    return _YAML.load(text)


def dump(data: Any) -> str:
    out = io.StringIO()
    _YAML.dump(data, out)
    return out.getvalue()


ROOT = Path(__file__).resolve().parents[2]
ROBOT = load((ROOT / "configs/bar_lite.yaml").read_text())
CHART = load((ROOT / "statecharts/mode_manager.yaml").read_text())
HANG_S = 60
"""Generous: one validate takes well under a second, even on a loaded machine."""
SETTINGS = settings(max_examples=15, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])
NUMBER_PATHS = [
    ("controller_manager", "update_rate"),
    ("robot", "stiffness_limit"),
    ("robot", "joints", 0, "velocity_limit"),
    ("controller_manager", "controllers", "remote_policy_controller", "params",
     "stale_command_timeout_ms"),
]
BAD_NUMBERS = st.one_of(st.just(math.inf), st.just(-math.inf), st.just(math.nan),
                        st.booleans(), st.just(1e300), st.just(-1e300), st.text(max_size=5))


def setup(tmp: Path, robot: dict[str, Any], chart: dict[str, Any]) -> Path:
    configs = tmp / "configs"
    if configs.exists():
        shutil.rmtree(tmp)
    configs.mkdir(parents=True)
    for name in ("models", "policies"):
        (configs / name).symlink_to(ROOT / "configs" / name)
    (tmp / "statecharts").mkdir()
    (tmp / "statecharts" / "mode_manager.yaml").write_text(dump(chart))
    path = configs / "robot.yaml"
    path.write_text(dump(robot))
    return path


def copy(data: Any) -> Any:
    return load(dump(data))


def put(data: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


class Hang(Exception):
    """validate took longer than HANG_S on one file."""


def _alarm(signum: int, frame: Any) -> None:
    raise Hang(f"validate did not finish within {HANG_S} s")


def validate(tmp: Path, robot: dict[str, Any], chart: dict[str, Any]) -> list[Problem]:
    """validate_path on the mutated files: located problems only, no traceback, no hang."""
    path = setup(tmp, robot, chart)
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_S)
    try:
        report = validate_path(path)  # any exception (a traceback) fails the test
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    for p in report.problems:
        assert isinstance(p, Problem) and p.message, p
        assert p.location is not None, f"unlocated problem: {p}"
    return report.problems


def walk(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += walk(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += walk(v, (*prefix, i))
    return out


ROBOT_PATHS = walk(ROBOT)
CHART_PATHS = walk(CHART)


@SETTINGS
@given(index=st.integers(0, len(ROBOT_PATHS) - 1),
       action=st.sampled_from(["delete", "number", "string", "none"]),
       number=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                        st.integers(-10**12, 10**12)))
def test_any_robot_mutation_gives_problems_or_ok_never_a_crash(
    tmp_path_factory: Any, index: int, action: str, number: Any
) -> None:
    robot = copy(ROBOT)
    path = ROBOT_PATHS[index]
    parent: Any = robot
    for key in path[:-1]:
        parent = parent[key]
    if action == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = {"number": number, "string": "x" * 3, "none": None}[action]
    validate(tmp_path_factory.mktemp("robot"), robot, CHART)


@SETTINGS
@given(index=st.integers(0, len(CHART_PATHS) - 1),
       action=st.sampled_from(["delete", "retarget", "controller", "none"]),
       state=st.sampled_from(["zero_torque", "damping", "standby", "remote", "locomotion",
                              "finished", "stiff", "nowhere"]),
       controller=st.sampled_from(["zero_torque_controller", "standby_controller",
                                   "rl_policy_controller", "joint_state_broadcaster"]))
def test_any_chart_mutation_gives_problems_or_ok_never_a_crash(
    tmp_path_factory: Any, index: int, action: str, state: str, controller: str
) -> None:
    chart = copy(CHART)
    path = CHART_PATHS[index]
    parent: Any = chart
    for key in path[:-1]:
        parent = parent[key]
    if action == "delete":
        del parent[path[-1]]
    elif action == "retarget":
        parent[path[-1]] = state
    elif action == "controller":
        parent[path[-1]] = {"controller": controller}
    else:
        parent[path[-1]] = None
    validate(tmp_path_factory.mktemp("chart"), ROBOT, chart)


@SETTINGS
@given(where=st.sampled_from(NUMBER_PATHS), value=BAD_NUMBERS)
def test_a_non_finite_boolean_huge_or_string_number_is_never_ok(
    tmp_path_factory: Any, where: tuple[Any, ...], value: Any
) -> None:
    robot = copy(ROBOT)
    put(robot, where, value)
    assert validate(tmp_path_factory.mktemp("num"), robot, CHART)


@SETTINGS
@given(index=st.sampled_from([i for i, t in enumerate(CHART["statechart"]["transitions"])
                              if t["event"] == "load"]),
       guard=st.sampled_from([None, "not safety_ok", "standby_finished"]))
def test_a_load_edge_without_safety_ok_is_never_ok(
    tmp_path_factory: Any, index: int, guard: str | None
) -> None:
    chart = copy(CHART)
    t = chart["statechart"]["transitions"][index]
    if guard is None:
        t.pop("guard", None)
    else:
        t["guard"] = guard
    assert validate(tmp_path_factory.mktemp("load"), ROBOT, chart)


@SETTINGS
@given(key=st.sampled_from(["error_state", "initial"]),
       state=st.sampled_from(["standby", "remote", "locomotion", "stiff"]))
def test_an_unattended_state_retargeted_to_a_stiff_state_is_never_ok(
    tmp_path_factory: Any, key: str, state: str
) -> None:
    chart = copy(CHART)
    chart["statechart"][key] = state
    assert validate(tmp_path_factory.mktemp("stiff"), ROBOT, chart)
