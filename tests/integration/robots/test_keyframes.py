"""`bar init` on real models takes the standing pose from their keyframes."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from robot_models import bar, init, run_bar, yaml_vector

from bar.hardware import MujocoHardware
from bar.runtime.stack import make_hardware
from bar.validation import validate_path


def _keyframe_joints(model_file: Path, key: str) -> list[float]:
    model = mujoco.MjModel.from_xml_path(str(model_file))
    return model.key(key).qpos[7:].tolist()  # after the free joint


def test_the_standby_pose_is_the_models_standing_keyframe(menagerie: Path,
                                                          tmp_path: Path) -> None:
    scene = menagerie / "unitree_g1" / "scene.xml"
    robot = tmp_path / "g1.yaml"
    made = init(scene, robot)
    assert "keyframe 'stand'" in made.stdout
    text = robot.read_text()
    assert "keyframe: stand" in text
    pose = yaml_vector(text, "pose_segment_0")
    # The knees are at 1.28 rad in the keyframe, not 0: the robot's standing pose.
    assert np.allclose(pose, _keyframe_joints(scene, "stand"), atol=0.05)
    assert max(pose) > 1.0


def test_a_keyframe_named_on_the_command_line_is_used(menagerie: Path, tmp_path: Path) -> None:
    scene = menagerie / "unitree_g1" / "scene_mjx.xml"
    robot = tmp_path / "g1.yaml"
    init(scene, robot, "--keyframe", "knees_bent")
    pose = yaml_vector(robot.read_text(), "pose_segment_0")
    assert np.allclose(pose, _keyframe_joints(scene, "knees_bent"), atol=0.05)


def test_an_unknown_keyframe_is_refused_with_the_ones_there_are(menagerie: Path,
                                                                tmp_path: Path) -> None:
    scene = menagerie / "unitree_g1" / "scene_mjx.xml"
    result = bar("init", "--from-mjcf", str(scene), "-o", str(tmp_path / "g1.yaml"),
                     "--keyframe", "crouch")
    assert result.returncode == 1
    assert "crouch" in result.stderr and "'home'" in result.stderr
    assert "knees_bent" in result.stderr and "Traceback" not in result.stderr


def test_joints_outside_their_range_start_clamped_inside_it(mjlab_robots: Path,
                                                            tmp_path: Path) -> None:
    # mjlab's Go1 has no keyframe, and its calves' reference angle 0 is outside their range.
    robot = tmp_path / "go1.yaml"
    # A real process, so that the log's warnings reach its stderr as a user sees them.
    made = run_bar("init", "--from-mjcf", str(mjlab_robots / "unitree_go1" / "xmls" / "go1.xml"),
                   "-o", str(robot))
    assert made.returncode == 0, made.stdout + made.stderr
    assert "4 joint(s) start outside their range" in made.stdout
    assert "FR_calf_joint 0 outside" in made.stdout
    # bar init's own validation does not repeat the list as the hardware's warning.
    assert "clamped into it" not in made.stderr, made.stderr
    report = validate_path(robot)
    assert report.loaded is not None, report.problems
    hardware = make_hardware(report.loaded)
    hardware.read(0.0)
    limits = report.loaded.robot.joint_limits()
    lower = np.array([lim.position_min for lim in limits])
    upper = np.array([lim.position_max for lim in limits])
    q = hardware.state.position
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
    assert isinstance(hardware, MujocoHardware) and len(hardware.clamped) == 4
