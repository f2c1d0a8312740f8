"""Real robots from the first command: `bar init` → `bar sim` reaches standby and holds it.

One parametrized test over the models (the heaviest first), each on the shortest session
that proves the bring-up: soft, damping, standby (3 s), quit — with the velocity limits
``bar init`` took from motor presets, which the safety monitor checks every tick (no safety
event: no joint went faster than its motor). `bar init` validates the files
it writes exactly as `bar validate` does and fails when they have a problem, so its exit
status 0 is the validation.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from robot_models import ROOT, init, sim

SHORT = "0.3:damp,0.6:load,3.7:quit"
"""Soft, damping, standby (3 s), quit: the bring-up, cheaply."""

MODELS = [
    "menagerie:apptronik_apollo/scene.xml",
    "menagerie:unitree_g1/scene.xml",
    "menagerie:unitree_g1/scene.xml --base fixed",
    "mjlab:unitree_g1/xmls/g1.xml",
    "menagerie:unitree_h1/scene.xml",
    "menagerie:booster_t1/scene.xml",
    "menagerie:berkeley_humanoid/scene.xml",
    "menagerie:robotis_op3/scene.xml",
    "mjlab:unitree_go1/xmls/go1.xml",
    "bar:bar_lite.yaml --base floating",
]


def _robot_file(model: str, menagerie: Path, mjlab_robots: Path, tmp_path: Path) -> Path:
    source, _, rest = model.partition(":")
    rel, *extra = rest.split()
    if source == "bar":  # bar's own robot file, its base switched with one word
        for folder in ("configs", "statecharts"):
            shutil.copytree(ROOT / folder, tmp_path / folder)
        robot = tmp_path / "configs" / rel
        robot.write_text(robot.read_text().replace("base: fixed ", "base: floating "))
        return robot
    path = (menagerie if source == "menagerie" else mjlab_robots) / rel
    robot = tmp_path / "robot.yaml"
    made = init(path, robot, *extra)
    text = robot.read_text()
    floating = "fixed" not in extra
    assert ("support: {type: weld" in text) == floating
    assert ("has no floor" in made.stdout) == (source == "mjlab")
    # Velocity limits: Menagerie's actuators state efforts, so each joint gets the motor
    # preset they match (Apollo's largest, up to 494 N m, exceed every preset); mjlab's files
    # have no actuators, hence no effort to match, and keep bar's default.
    joints = [ln for ln in text.splitlines() if ln.strip().startswith("- {name:")]
    from_preset = [ln for ln in joints if "# velocity: preset " in ln]
    if source == "mjlab":
        assert not from_preset and all("velocity: bar's default" in ln for ln in joints)
    elif "apollo" in rel:
        assert from_preset and all("velocity: preset" in ln or "no preset covers" in ln
                                   for ln in joints)
    else:
        assert from_preset == joints, [ln for ln in joints if ln not in from_preset]
    return robot


@pytest.mark.parametrize("model", MODELS)
def test_a_real_robot_reaches_standby_and_holds_its_pose(
    model: str, menagerie: Path, mjlab_robots: Path, tmp_path: Path
) -> None:
    robot = _robot_file(model, menagerie, mjlab_robots, tmp_path)
    # bar_lite's own standby has two segments of 2 s.
    ran, summary = sim(robot, SHORT.replace("3.7:quit", "4.7:quit") if "bar_lite" in model
                       else SHORT)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert [t["to"] for t in summary["transitions"]] == ["damping", "standby", "finished"]
    assert summary["safety_events"] == [], summary["safety_events"]
    assert summary["standby_pose_error_rad"] < 0.1
    base = summary["base"]
    if "fixed" in model:
        assert base is None
    else:
        assert base["fell"] is False and base["support_released_at_s"] is None
        assert base["tilt_max_rad"] < 0.1
        assert max(abs(d) for d in base["displacement_m"]) < 0.05
