"""`bar init` and `bar validate` on URDF, which MuJoCo compiles too."""

from __future__ import annotations

from pathlib import Path

from robot_models import bar, init, sim

LINK = ('<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>'
        '<inertia ixx="0.004" iyy="0.004" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>'
        '<collision><origin xyz="0 0 0.1"/><geometry>{geometry}</geometry></collision></link>')
JOINT = ('<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
         '<origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>'
         '<limit lower="-1.5" upper="1.5" effort="20" velocity="5"/></joint>')


def _urdf(path: Path, lower_geometry: str = '<cylinder radius="0.03" length="0.2"/>') -> Path:
    box = '<box size="0.1 0.1 0.1"/>'
    path.write_text(
        '<?xml version="1.0"?>\n<robot name="arm">'
        + LINK.format(name="base", geometry=box)
        + LINK.format(name="upper", geometry='<cylinder radius="0.03" length="0.2"/>')
        + LINK.format(name="lower", geometry=lower_geometry)
        + JOINT.format(name="shoulder", parent="base", child="upper")
        + JOINT.format(name="elbow", parent="upper", child="lower")
        + "</robot>\n"
    )
    return path


def test_a_urdf_arm_is_initialised_validated_and_simulated(tmp_path: Path) -> None:
    robot = tmp_path / "arm.yaml"
    made = init(_urdf(tmp_path / "arm.urdf"), robot)
    text = robot.read_text()
    assert "model: arm.urdf" in text and "base: fixed" in text
    # The URDF's velocity limit, which MuJoCo's URDF reader drops, read from the URDF itself.
    assert "{name: elbow, position_limits: [-1.5, 1.5], velocity_limit: 5, effort_limit: 20}" \
        in text
    assert made.stdout.rstrip().endswith("OK — try: bar sim " + str(robot))
    assert bar("validate", str(robot)).returncode == 0
    ran, summary = sim(robot, "0.2:damp,0.4:load,3.6:quit")
    assert ran.returncode == 0, ran.stdout
    assert summary["standby_pose_error_rad"] < 0.05


def test_a_urdf_gets_a_floating_base_and_its_support_when_asked(tmp_path: Path) -> None:
    robot = tmp_path / "arm.yaml"
    init(_urdf(tmp_path / "arm.urdf"), robot, "--base", "floating")
    assert "base: floating" in robot.read_text() and "support:" in robot.read_text()


def test_a_urdf_with_package_meshes_is_refused_clearly(tmp_path: Path) -> None:
    urdf = _urdf(tmp_path / "arm.urdf",
                 '<mesh filename="package://arm_description/meshes/lower.stl"/>')
    result = bar("init", "--from-mjcf", str(urdf), "-o", str(tmp_path / "arm.yaml"))
    assert result.returncode == 1
    assert "package://" in result.stderr and str(urdf) in result.stderr
    assert "Traceback" not in result.stderr and "internal error" not in result.stderr


def test_bar_validate_names_a_urdf_that_does_not_compile(tmp_path: Path) -> None:
    robot = tmp_path / "arm.yaml"
    init(_urdf(tmp_path / "arm.urdf"), robot)
    _urdf(tmp_path / "arm.urdf", '<mesh filename="package://arm_description/meshes/x.stl"/>')
    result = bar("validate", str(robot))
    assert result.returncode == 1
    assert "arm.urdf" in result.stdout + result.stderr and "package://" in result.stdout
    assert "Traceback" not in result.stdout + result.stderr
