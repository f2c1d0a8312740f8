"""check_chart and ``bar validate`` on the shipped chart and on one broken chart per check.

Every broken chart is the shipped one with one edit; each must give its own error, located
at the chart file's line of the offending state or transition.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from in_process import bar_main

from bar.config import LoadedConfig
from bar.errors import Problem
from bar.modes.checks import ControllerFacts, check_chart, explore, guard_valuations
from bar.modes.spec import EVENTS, load_chart
from bar.validation import controller_facts, validate_path

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = ROOT / "statecharts/mode_manager.yaml"
BAR_LITE = ROOT / "configs/bar_lite.yaml"
SHIPPED_TEXT = SHIPPED.read_text()
LOCATED = re.compile(r"^(?P<file>/\S+?):(?P<line>\d+):(?P<col>\d+): (?P<rest>.+)$")


@pytest.fixture(scope="module")
def loaded() -> LoadedConfig:
    report = validate_path(BAR_LITE)
    assert report.loaded is not None, report.problems
    return report.loaded


@pytest.fixture(scope="module")
def facts(loaded: LoadedConfig) -> ControllerFacts:
    return controller_facts(loaded)


def edit(*replacements: tuple[str, str]) -> str:
    text = SHIPPED_TEXT
    for old, new in replacements:
        assert text.count(old) == 1, f"edit target not unique: {old!r}"
        text = text.replace(old, new)
    return text


def line_of(text: str, needle: str) -> int:
    """1-based line of the first line containing ``needle``."""
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    raise AssertionError(f"{needle!r} not in the chart")


T_LOAD = "    - {event: load, source: damping, target: standby, guard: safety_ok}"
T_REMOTE = "    - {event: start_remote, source: standby, target: remote, guard: standby_finished}"
T_LOCO = ("    - {event: start_locomotion, source: standby, target: locomotion, "
          "guard: standby_finished}")
T_QUIT = "    - {event: quit, source: any, target: finished}"
T_SAFETY = "    - {event: safety_fault, source: stiff, target: damping, kind: safety}"
T_FB_DAMPING = "    - {event: fallback, source: damping, target: zero_torque, kind: fallback}"
T_DAMP_STIFF = "    - {event: damp, source: stiff, target: damping}"
PARKED = ("    finished:\n", "    parked:\n      controller: zero_torque_controller\n"
          "    finished:\n")


@dataclass(frozen=True)
class Broken:
    """One broken chart: its text, the expected message, the line it must point at."""

    id: str
    text: str
    message: str
    at: str
    """Text on the offending line (the first line containing it)."""

    @property
    def line(self) -> int:
        return line_of(self.text, self.at)


BROKEN = [
    Broken("unknown_state_in_transition",
           edit((T_LOAD, T_LOAD.replace("source: damping", "source: dampng"))),
           "source state 'dampng' does not exist", "source: dampng"),
    Broken("transition_to_nowhere",
           edit((T_LOAD, T_LOAD.replace("target: standby", "target: stanby"))),
           "target state 'stanby' does not exist", "target: stanby"),
    Broken("unknown_guard",
           edit((T_LOAD, T_LOAD.replace("guard: safety_ok", "guard: battery_ok"))),
           "unknown guard 'battery_ok'", "guard: battery_ok"),
    Broken("unknown_event",
           edit((T_LOAD, T_LOAD + "\n    - {event: jump, source: standby, target: damping}")),
           "unknown event 'jump'", "event: jump"),
    Broken("controller_the_robot_does_not_have",
           edit(("controller: rl_policy_controller", "controller: jump_controller")),
           "controller 'jump_controller' is not defined in the robot's controller_manager",
           "controller: jump_controller"),
    Broken("unreachable_state",
           edit((T_LOCO + "\n", "")),
           "state locomotion is not reachable from zero_torque", "    locomotion:"),
    Broken("stiff_state_without_safety_edge",
           edit((T_SAFETY, T_SAFETY.replace("source: stiff", "source: [standby, remote]"))),
           "stiff state locomotion has no safety-fault edge to a soft state",
           "    locomotion:"),
    Broken("policy_state_without_the_finished_guard",
           edit((T_REMOTE, T_REMOTE.replace(", guard: standby_finished", ""))),
           "policy state remote is entered from standby on start_remote without "
           "standby_finished", "event: start_remote"),
    Broken("policy_state_not_from_standby",
           edit((T_REMOTE, T_REMOTE.replace("source: standby", "source: damping"))),
           "policy state remote is entered from damping on start_remote not from a standby "
           "state", "event: start_remote"),
    Broken("missing_fallback_mirror",
           edit((T_FB_DAMPING + "\n", "")),
           "damping_controller falls back to zero_torque_controller, but state damping has "
           "no fallback transition", "    damping:"),
    Broken("extra_fallback_mirror",
           edit((T_FB_DAMPING, T_FB_DAMPING + "\n    - {event: fallback, source: zero_torque, "
                                              "target: damping, kind: fallback}")),
           "state zero_torque has a fallback transition, but zero_torque_controller has no "
           "fallback_controllers", "    zero_torque:"),
    Broken("quit_not_reachable",
           edit(PARKED, (T_QUIT, T_QUIT.replace("source: any",
                                                "source: [zero_torque, damping, stiff]")
                         + "\n    - {event: load, source: zero_torque, target: parked, "
                                                  "guard: safety_ok}")),
           "no quit (final) state is reachable from parked", "    parked:"),
    Broken("ambiguous_event",
           edit((T_DAMP_STIFF, T_DAMP_STIFF + "\n    - {event: damp, source: stiff, "
                                              "target: zero_torque}")),
           "event damp from standby matches transitions 1 and 2 with no guard to tell them "
           "apart", "target: zero_torque}"),
    Broken("state_id_equal_to_an_event_name",
           edit(("    finished:\n", "    quit:\n"), (T_QUIT, T_QUIT.replace("finished", "quit"))),
           "state id 'quit' is reserved or not an identifier", "    quit:"),
]


def write(tmp_path: Path, text: str, name: str = "chart.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def located(problem: Problem) -> tuple[str, int]:
    assert problem.location is not None, problem
    return problem.location.file, problem.location.line


# ------------------------------------------------------------------- shipped
def test_shipped_chart_has_no_problems_against_bar_lite(facts: ControllerFacts) -> None:
    assert check_chart(load_chart(SHIPPED), facts) == []


def test_shipped_chart_has_no_problems_on_its_own() -> None:
    assert check_chart(load_chart(SHIPPED), None) == []


def test_exhaustive_relation_covers_every_state_event_and_guard_value() -> None:
    chart = load_chart(SHIPPED)
    relation = explore(chart)
    states = {s for s in chart.leaves()} - {"finished"}
    assert {(s, e, g) for s, e, g in relation} == {
        (s, e, g) for s in states for e in EVENTS for g in guard_valuations()}
    finished = (("safety_ok", False), ("standby_finished", True))
    unfinished = (("safety_ok", True), ("standby_finished", False))
    assert relation[("standby", "start_remote", finished)] == "remote"
    assert relation[("standby", "start_remote", unfinished)] == "standby"
    assert relation[("damping", "load", finished)] == "damping"  # safety not ok
    assert relation[("damping", "load", unfinished)] == "standby"
    for s in states:
        assert relation[(s, "quit", finished)] == "finished"


# -------------------------------------------------------------------- broken
@pytest.mark.parametrize("case", BROKEN, ids=lambda c: c.id)
def test_each_broken_chart_gives_its_own_error_at_the_offending_line(
    tmp_path: Path, facts: ControllerFacts, case: Broken
) -> None:
    path = write(tmp_path, case.text)
    problems = check_chart(load_chart(path), facts)
    assert len(problems) == 1, [str(p) for p in problems]
    problem = problems[0]
    assert case.message in problem.message
    assert located(problem) == (str(path), case.line), str(problem)
    assert str(problem).startswith(f"{path}:{case.line}:")


def test_every_check_has_a_distinct_message(facts: ControllerFacts, tmp_path: Path) -> None:
    messages = []
    for case in BROKEN:
        problems = check_chart(load_chart(write(tmp_path, case.text, f"{case.id}.yaml")), facts)
        messages.append(problems[0].message)
    assert len(set(messages)) == len(BROKEN)


def test_a_chart_with_several_problems_reports_them_all(tmp_path: Path) -> None:
    text = edit((T_LOAD, T_LOAD.replace("source: damping", "source: dampng")
                 .replace("guard: safety_ok", "guard: battery_ok")),
                (T_REMOTE, T_REMOTE.replace("target: remote", "target: remot")),
                (T_QUIT, T_QUIT.replace("event: quit", "event: exit")))
    path = write(tmp_path, text)
    problems = check_chart(load_chart(path), None)
    load, remote, quit_ = (line_of(text, n) for n in ("source: dampng", "target: remot",
                                                          "event: exit"))
    assert sorted((p.location.line, p.path) for p in problems if p.location) == [
        (load, "statechart.transitions[2].guard"),
        (load, "statechart.transitions[2].source"),
        (remote, "statechart.transitions[3].target"),
        (quit_, "statechart.transitions[5].event"),
    ]
    assert len(problems) == 4


def test_a_controller_check_needs_the_robot_facts(tmp_path: Path) -> None:
    case = next(c for c in BROKEN if c.id == "controller_the_robot_does_not_have")
    assert check_chart(load_chart(write(tmp_path, case.text)), None) == []


# ------------------------------------------------------------- bar validate
def bar_validate(*files: Path | str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    """``bar validate FILES``: the console script's ``main``, in this process."""
    done = bar_main("validate", *files, cwd=cwd)
    assert "Traceback" not in done.stdout + done.stderr, done.stdout + done.stderr
    return done


def robot_with_chart(directory: Path, chart_text: str) -> Path:
    """bar_lite in ``directory`` with ``mode_manager.statechart`` naming a chart beside it.

    Everything else the robot file refers to (models, policies) is linked from configs/,
    so its relative paths still resolve.
    """
    directory.mkdir(parents=True, exist_ok=True)
    for entry in BAR_LITE.parent.iterdir():
        if entry != BAR_LITE:
            (directory / entry.name).symlink_to(entry)
    write(directory, chart_text)
    robot = directory / "robot.yaml"
    robot.write_text(BAR_LITE.read_text() + "\nmode_manager:\n  statechart: chart.yaml\n")
    return robot


def test_bar_validate_prints_every_broken_chart_problem_with_file_line_col(
    tmp_path: Path,
) -> None:
    robots = [robot_with_chart(tmp_path / case.id, case.text) for case in BROKEN]
    done = bar_validate(*robots)
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    for case, robot in zip(BROKEN, robots, strict=True):
        chart = robot.parent / "chart.yaml"
        hits = [m for line in lines if (m := LOCATED.match(line))
                and m["file"] == str(chart)]
        assert len(hits) == 1, (case.id, lines)
        assert int(hits[0]["line"]) == case.line
        assert int(hits[0]["col"]) >= 1
        assert case.message in hits[0]["rest"]
        assert f"{robot}: 1 problem" in lines


def test_bar_validate_on_a_robot_whose_chart_has_several_problems_exits_1(
    tmp_path: Path,
) -> None:
    text = edit((T_LOAD, T_LOAD.replace("guard: safety_ok", "guard: battery_ok")),
                (T_REMOTE, T_REMOTE.replace("target: remote", "target: remot")))
    robot = robot_with_chart(tmp_path, text)
    done = bar_validate(robot)
    assert done.returncode == 1
    chart = tmp_path / "chart.yaml"
    guard, target = line_of(text, "battery_ok"), line_of(text, "target: remot")
    assert f"{chart}:{guard}:" in done.stdout and "unknown guard 'battery_ok'" in done.stdout
    assert f"{chart}:{target}:" in done.stdout
    assert "target state 'remot' does not exist" in done.stdout
    assert f"{robot}: 2 problems" in done.stdout


def test_bar_validate_a_chart_alone_exits_0() -> None:
    done = bar_validate("statecharts/mode_manager.yaml")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "statecharts/mode_manager.yaml: OK" in done.stdout


def test_bar_validate_a_broken_chart_alone_exits_1(tmp_path: Path) -> None:
    case = next(c for c in BROKEN if c.id == "transition_to_nowhere")
    chart = write(tmp_path, case.text)
    done = bar_validate(chart)
    assert done.returncode == 1
    assert f"{chart}:{case.line}:" in done.stdout and case.message in done.stdout


def test_bar_validate_robot_with_the_shipped_chart_exits_0(tmp_path: Path) -> None:
    robot = robot_with_chart(tmp_path, SHIPPED_TEXT)
    done = bar_validate(robot)
    assert done.returncode == 0, done.stdout
    assert done.stdout.strip() == f"{robot}: OK"
