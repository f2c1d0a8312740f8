"""``bar diagram``: formats, files, exit codes, and the plain message without Graphviz."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pydot
import pytest
from statemachine.io import load

from bar.cli.main import main
from bar.modes.export import GRAPHVIZ_MISSING, to_dot, to_mermaid, to_scxml
from bar.modes.spec import load_chart

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "configs" / "bar_lite.yaml"
CHART = REPO / "statecharts" / "mode_manager.yaml"
VENV_BIN = Path(sys.executable).parent


def bar(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """Run the CLI in a subprocess from the repository root."""
    return subprocess.run(
        [sys.executable, "-m", "bar.cli.main", *args], cwd=REPO, env=env,
        capture_output=True, text=True, timeout=120, check=False,
    )


@pytest.fixture
def in_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)


def test_default_is_the_bar_lite_chart_as_mermaid(
    in_repo: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diagram"]) == 0
    out = capsys.readouterr()
    assert out.out == to_mermaid(load_chart(CHART))
    assert out.err == ""


def test_robot_file_and_chart_file_give_the_same_diagram(
    capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diagram", str(CONFIG), "--format", "dot"]) == 0
    from_robot = capsys.readouterr().out
    assert main(["diagram", str(CHART), "--format", "dot"]) == 0
    from_chart = capsys.readouterr().out
    assert from_robot == from_chart == to_dot(load_chart(CHART))
    assert pydot.graph_from_dot_data(from_robot)


def test_scxml_to_a_file_loads_with_python_statemachine(tmp_path: Path) -> None:
    out = tmp_path / "mode_manager.scxml"
    result = bar("diagram", str(CONFIG), "--format", "scxml", "-o", str(out))
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""
    text = out.read_text(encoding="utf-8")
    assert text == to_scxml(load_chart(CHART))
    machine = load(text, format="scxml")
    assert {s.id for s in machine.states_map.values()} >= {"zero_torque", "standby", "finished"}


@pytest.mark.skipif(shutil.which("dot") is None,
                    reason="Graphviz's dot is not installed (apt-get install graphviz)")
def test_svg_with_graphviz(tmp_path: Path) -> None:
    out = tmp_path / "chart.svg"
    result = bar("diagram", "--format", "svg", "-o", str(out))
    assert result.returncode == 0, result.stderr
    svg = out.read_text(encoding="utf-8")
    assert "<svg" in svg and ">remote_policy_controller</text>" in svg


def test_svg_without_graphviz_says_so_plainly(tmp_path: Path) -> None:
    bin_dir = VENV_BIN if shutil.which("dot", path=str(VENV_BIN)) is None else tmp_path
    env = {k: v for k, v in os.environ.items() if k != "BAR_DEBUG"}
    env["PATH"] = str(bin_dir)  # only the venv's bin: no Graphviz on it
    out = tmp_path / "chart.svg"
    result = bar("diagram", "--format", "svg", "-o", str(out), env=env)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr + result.stdout
    assert result.stderr.strip() == f"bar diagram: error: {GRAPHVIZ_MISSING}"
    assert "needs Graphviz" in result.stderr
    assert not out.exists()
    # The other formats still work there.
    assert bar("diagram", "--format", "dot", env=env).returncode == 0


def test_invalid_chart_prints_its_problems(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad_chart.yaml"
    bad.write_text(CHART.read_text(encoding="utf-8").replace(
        "target: remote, guard", "target: remoot, guard"), encoding="utf-8")
    assert main(["diagram", str(bad)]) == 1
    out = capsys.readouterr()
    assert out.out == ""
    assert f"{bad}:" in out.err and "'remoot' does not exist" in out.err
    assert "1 problem; no diagram drawn" in out.err


def test_invalid_robot_file_prints_its_problems(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = tmp_path / "robot.yaml"
    robot.write_text(CONFIG.read_text(encoding="utf-8").replace(
        "update_rate: 500", "update_rate: -1"), encoding="utf-8")
    assert main(["diagram", str(robot)]) == 1
    out = capsys.readouterr()
    assert out.out == ""
    assert "update_rate" in out.err and "no diagram drawn" in out.err


def test_unreadable_file_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["diagram", str(tmp_path / "missing.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_unwritable_output_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["diagram", str(CHART), "-o", str(tmp_path / "no" / "such" / "dir.mmd")]) == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and "Traceback" not in err


def test_unknown_format_is_a_usage_error() -> None:
    result = bar("diagram", "--format", "png")
    assert result.returncode == 2
    assert "invalid choice" in result.stderr and "Traceback" not in result.stderr
