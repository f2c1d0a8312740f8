"""The chart checks that keep stiffness attended, and the exhaustive checker's linear work.

Each broken chart is the shipped one with one edit; each must be refused with a located
error at the offending key, judged by the controllers' declared kinds (bar_lite's robot).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bar.config import LoadedConfig
from bar.modes.checks import ControllerFacts, ExploreStats, check_chart
from bar.modes.spec import EVENTS, GUARDS, load_chart, parse_chart
from bar.validation import controller_facts, validate_path

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = ROOT / "statecharts/mode_manager.yaml"
TEXT = SHIPPED.read_text()
T_LOAD = "    - {event: load, source: damping, target: standby, guard: safety_ok}"
T_DAMP_STIFF = "    - {event: damp, source: stiff, target: damping}"


@pytest.fixture(scope="module")
def facts() -> ControllerFacts:
    report = validate_path(ROOT / "configs/bar_lite.yaml")
    assert isinstance(report.loaded, LoadedConfig), report.problems
    return controller_facts(report.loaded)


def edit(*pairs: tuple[str, str]) -> str:
    text = TEXT
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


FINAL_CONTROLLER = "controller: standby_controller  # final"

CASES = [
    ("error_state_stiff", edit(("error_state: damping", "error_state: standby")),
     "error_state standby is bound to a stiff controller", "error_state: standby"),
    ("initial_stiff", edit(("initial: zero_torque", "initial: stiff")),
     "initial stiff is bound to a stiff controller", "initial: stiff"),
    ("final_stiff", edit(("      final: true\n      controller: damping_controller",
                          "      final: true\n      " + FINAL_CONTROLLER)),
     "final state finished is bound to a stiff controller", FINAL_CONTROLLER),
    ("load_without_guard", edit((T_LOAD, T_LOAD.replace(", guard: safety_ok", ""))),
     "a load transition needs guard: safety_ok", "event: load"),
    ("load_with_negated_guard", edit((T_LOAD, T_LOAD.replace("safety_ok", "not safety_ok"))),
     "a load transition must be guarded by safety_ok, not 'not safety_ok'", "event: load"),
    ("damp_to_stiff", edit((T_DAMP_STIFF, T_DAMP_STIFF.replace("source: stiff",
                                                               "source: zero_torque")
                            .replace("target: damping", "target: standby")),
                           ("    - {event: damp, source: zero_torque, target: damping}\n", "")),
     "damp targets standby, which is stiff", "source: zero_torque, target: standby"),
    ("stiff_without_damp", edit((T_DAMP_STIFF, T_DAMP_STIFF.replace("source: stiff",
                                                                    "source: [standby, remote]"))),
     "state locomotion can be stiff and has no damp edge to a soft state", "    locomotion:"),
    ("soft_true_on_stiff", edit(("          controller: remote_policy_controller\n",
                                 "          controller: remote_policy_controller\n"
                                 "          soft: true\n")),
     "soft: true, but remote_policy_controller is a policy controller", "soft: true"),
]


@pytest.mark.parametrize(("text", "message", "at"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_each_stiffness_rule_refuses_its_chart_at_the_offending_line(
    tmp_path: Path, facts: ControllerFacts, text: str, message: str, at: str
) -> None:
    path = tmp_path / "chart.yaml"
    path.write_text(text)
    problems = check_chart(load_chart(path), facts)
    hits = [p for p in problems if message in p.message]
    assert len(hits) == 1, [str(p) for p in problems]
    expected = line_of(text, at)
    assert hits[0].location is not None
    assert (hits[0].location.file, hits[0].location.line) == (str(path), expected), str(hits[0])


def test_a_damp_edge_on_a_compound_parent_covers_its_children(facts: ControllerFacts) -> None:
    """The shipped chart has damp only on `stiff`; none of its children is reported."""
    assert check_chart(load_chart(SHIPPED), facts) == []


def test_a_chart_alone_is_still_checked_for_load_guards() -> None:
    chart = parse_chart(edit((T_LOAD, T_LOAD.replace(", guard: safety_ok", ""))))
    assert [p.message.split(" (")[0] for p in check_chart(chart, None)] == [
        "a load transition needs guard: safety_ok"]


# ------------------------------------------------------------------ linear work
def chain_chart(n: int) -> str:
    """zero_torque, damping, finished and n - 3 stiff states in a chain of load edges."""
    k = n - 3
    lines = ["statechart:", "  initial: zero_torque", "  error_state: damping", "  states:",
             "    zero_torque: {controller: zero_torque_controller}",
             "    damping: {controller: damping_controller}",
             "    stiff:", "      initial: s0", "      states:"]
    lines += [f"        s{i}: {{controller: standby_controller}}" for i in range(k)]
    lines += ["    finished: {final: true, controller: damping_controller}", "  transitions:",
              "    - {event: damp, source: zero_torque, target: damping}",
              "    - {event: damp, source: stiff, target: damping}",
              "    - {event: load, source: damping, target: s0, guard: safety_ok}",
              "    - {event: quit, source: any, target: finished}",
              "    - {event: safety_fault, source: stiff, target: damping, kind: safety}",
              "    - {event: fallback, source: stiff, target: damping, kind: fallback}",
              "    - {event: fallback, source: damping, target: zero_torque, kind: fallback}"]
    lines += [f"    - {{event: load, source: s{i}, target: s{i + 1}, guard: safety_ok}}"
              for i in range(k - 1)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("n", [10, 40, 100])
def test_the_exhaustive_check_does_linear_work_in_the_number_of_states(
    facts: ControllerFacts, n: int
) -> None:
    stats = ExploreStats()
    problems = check_chart(parse_chart(chain_chart(n)), facts, stats)
    assert problems == []
    assert stats.machine_classes == 1
    assert stats.states == n - 1  # every non-final state, each explored once
    bound = (n - 1) * len(EVENTS) * 2 ** len(GUARDS)
    assert stats.sends <= bound
    # the machine is restored per state, never rebuilt per event or per state
    assert stats.machines == 1
