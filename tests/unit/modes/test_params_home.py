"""ModeManagerParams and JoyBindings live beside the mode manager, a schema of their own."""

from __future__ import annotations

import ast
from pathlib import Path

from bar.config.robot import RobotConfig
from bar.modes.params import JoyBindings, ModeManagerParams

BAR = Path(__file__).resolve().parents[3] / "bar"


def bar_imports(path: Path) -> set[str]:
    """The bar modules ``path`` imports, anywhere in its body."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("bar"):
            out.add(node.module or "")
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("bar")}
    return out


def test_the_params_module_needs_nothing_of_the_mode_manager_or_the_config() -> None:
    """The robot file's schema takes them from here without an edge to the node or the chart."""
    assert bar_imports(BAR / "modes" / "params.py") <= {"bar.spec", "bar.topics"}
    assert "bar.modes.params" in bar_imports(BAR / "config" / "robot.py")
    upward = {p.name: i for p in (BAR / "modes").rglob("*.py")
              if (i := {m for m in bar_imports(p) if m.startswith("bar.config")})}
    assert upward == {}


def test_the_robot_file_validates_its_mode_manager_section_with_them() -> None:
    assert RobotConfig.model_fields["mode_manager"].annotation is ModeManagerParams
    assert ModeManagerParams.model_fields["joy"].annotation is JoyBindings
