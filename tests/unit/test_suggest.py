"""bar.suggest: one did-you-mean rule for every unknown name bar reports."""

from __future__ import annotations

import ast
from pathlib import Path

from bar.suggest import closest, did_you_mean

BAR = Path(__file__).resolve().parents[2] / "bar"


def test_a_typo_gets_the_closest_known_name() -> None:
    assert closest("stifness_limit", ["damping_limit", "stiffness_limit"]) == "stiffness_limit"
    assert did_you_mean("bar/DampingControler", ["bar/DampingController", "bar/Standby"]) == (
        "; did you mean 'bar/DampingController'?")


def test_a_name_given_in_part_gets_the_known_name_holding_it() -> None:
    assert closest("zero_torque", ["damping_controller", "zero_torque_controller"]) == (
        "zero_torque_controller")


def test_a_short_or_distant_name_suggests_nothing() -> None:
    assert closest("zzzzzzzz", ["bar/DampingController"]) is None
    assert closest("a", ["damping", "standby"]) is None  # 'a' is in both: no guess
    assert did_you_mean("zzzzzzzz", ["knee"]) == ""


def test_no_module_but_suggest_calls_difflib() -> None:
    """The rule lives in one place: a second copy would drift (there were 8, cutoffs 0.4-0.7)."""
    users = sorted(str(p.relative_to(BAR)) for p in BAR.rglob("*.py")
                   if any(isinstance(n, ast.Import | ast.ImportFrom)
                          and "difflib" in [a.name for a in n.names] + [getattr(n, "module", "")]
                          for n in ast.walk(ast.parse(p.read_text()))))
    assert users == ["suggest.py"]
