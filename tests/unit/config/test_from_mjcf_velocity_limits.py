"""``bar init``'s velocity limits: --motor, else the URDF, else the matched preset, else 20."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from bar.config.from_mjcf import inspect_model, parse_motor_choices, robot_yaml
from bar.config.load import load_config

# A small arm: actuator force ranges 88 and 139 N m (the G1's two 7520 motors), one with
# gear 2 (its joint gets 2 × 60 N m), one stronger than every preset, one joint without an
# actuator, and a slide joint.
MJCF = """
<mujoco model="arm">
  <worldbody>
    <geom type="plane" size="2 2 0.1"/>
    <body name="base" pos="0 0 0.5">
      <geom type="box" size="0.1 0.1 0.1" mass="5"/>
      <body name="a"><joint name="hip" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="1"/>
        <body name="b" pos="0 0 -0.3"><joint name="knee" axis="0 1 0" range="0 2"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="1"/>
          <body name="c" pos="0 0 -0.3"><joint name="ankle" axis="0 1 0" range="-1 1"/>
            <geom type="box" size="0.05 0.05 0.02" mass="0.5"/>
            <body name="d"><joint name="toe" axis="0 1 0" range="-1 1"/>
              <geom type="box" size="0.02 0.02 0.02" mass="0.1"/>
              <body name="e"><joint name="big" axis="1 0 0" range="-1 1"/>
                <geom type="box" size="0.02 0.02 0.02" mass="0.1"/>
                <body name="f"><joint name="slider" type="slide" axis="0 0 1" range="0 0.1"/>
                  <geom type="box" size="0.01 0.01 0.01" mass="0.1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="hip" ctrlrange="-1 1" gear="1" forcerange="-88 88" forcelimited="true"/>
    <motor joint="knee" ctrlrange="-1 1" forcerange="-139 139" forcelimited="true"/>
    <motor joint="ankle" ctrlrange="-1 1" gear="2" forcerange="-30 30" forcelimited="true"/>
    <motor joint="big" ctrlrange="-1 1" forcerange="-900 900" forcelimited="true"/>
  </actuator>
</mujoco>
"""


@pytest.fixture
def arm(tmp_path: Path) -> Path:
    path = tmp_path / "arm.xml"
    path.write_text(MJCF)
    return path


def _limits(path: Path, *motor: str) -> dict[str, tuple[float, str, str]]:
    info = inspect_model(path, motors=parse_motor_choices(motor))
    return {j.name: (j.velocity, j.velocity_from, j.velocity_note) for j in info.joints}


def test_each_joint_gets_the_preset_its_effort_matches_or_bars_default(arm: Path) -> None:
    limits = _limits(arm)
    assert limits["hip"][:2] == (32.0, "preset")  # G1_7520_14: 88 N m, 32 rad/s
    assert "G1_7520_14" in limits["hip"][2]
    assert limits["knee"][:2] == (20.0, "preset")  # G1_7520_22: 139 N m, 20 rad/s
    # gear 2 × 30 N m = 60 N m at the joint: Booster T1's knee (60 N m, 11.7 rad/s)
    assert limits["ankle"][:2] == (11.7, "preset") and "60 N m" in limits["ankle"][2]
    assert limits["toe"][:2] == (20.0, "default")
    assert "no effort in the model" in limits["toe"][2]
    assert limits["big"][:2] == (20.0, "default") and "no preset covers 900" in limits["big"][2]
    assert limits["slider"][:2] == (2.0, "default") and "slide" in limits["slider"][2]


def test_a_motor_named_for_all_joints_or_some_wins_the_last_naming_a_joint(arm: Path) -> None:
    limits = _limits(arm, "DM8009", "k*=DM4340", "knee=AK80-64")
    assert limits["hip"][:2] == (45.0, "motor") and "--motor DM8009" in limits["hip"][2]
    assert limits["knee"][:2] == (8.0, "motor")  # AK80-64, named last for it
    assert "--motor knee=AK80-64" in limits["knee"][2]
    assert limits["slider"][1] == "default"  # a rotary motor does not drive a slide
    # A named motor weaker than the model's effort is used, and the comment says so.
    assert "below the effort 88" in limits["hip"][2]


def test_a_named_motor_gives_the_effort_limit_where_the_model_states_none(arm: Path) -> None:
    info = inspect_model(arm, motors=parse_motor_choices(["toe=DM4310"]))
    toe = next(j for j in info.joints if j.name == "toe")
    assert (toe.velocity, toe.effort) == (30.0, 10.0)
    assert "effort too" in toe.velocity_note


def test_a_family_matches_each_joint_among_its_motors(arm: Path) -> None:
    limits = _limits(arm, "damiao")
    assert limits["hip"][0] == 25.0 and "DM10010L" in limits["hip"][2]  # 88 N m → 200 N m
    assert limits["knee"][0] == 25.0 and "DM10010L" in limits["knee"][2]
    assert limits["big"][:2] == (20.0, "default")
    assert "--motor damiao: none covers 900" in limits["big"][2]


def test_a_urdf_velocity_beats_the_matched_preset_and_a_named_motor_beats_both(
    tmp_path: Path,
) -> None:
    urdf = tmp_path / "leg.urdf"
    urdf.write_text("""<robot name="leg">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="shin"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="knee" type="revolute"><parent link="base"/><child link="shin"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="2" effort="139" velocity="17.5"/></joint>
</robot>""")
    assert _limits(urdf)["knee"][:2] == (17.5, "urdf")
    assert _limits(urdf, "DM8009")["knee"][:2] == (45.0, "motor")


def test_an_unknown_motor_or_a_pattern_naming_no_joint_is_refused_plainly(arm: Path) -> None:
    with pytest.raises(ValueError, match=r"unknown motor preset 'DM8008'.*did you mean"):
        parse_motor_choices(["DM8008"])
    with pytest.raises(ValueError, match="nothing before '='"):
        parse_motor_choices(["=DM8009"])
    with pytest.raises(ValueError, match=r"no joint of arm.xml is named like 'elbow\*'"):
        inspect_model(arm, motors=parse_motor_choices(["elbow*=DM8009"]))


def test_the_robot_file_says_where_each_velocity_limit_came_from_and_loads(
    arm: Path, tmp_path: Path
) -> None:
    out = tmp_path / "arm.yaml"
    info = inspect_model(arm, motors=parse_motor_choices(["toe=DM4310"]))
    text, _ = robot_yaml(arm, out, "arm", info=info)
    lines = {ln.split("name: ")[1].split(",")[0]: ln for ln in text.splitlines()
             if ln.strip().startswith("- {name:")}
    assert "velocity_limit: 32," in lines["hip"]
    assert lines["hip"].endswith("# velocity: preset G1_7520_14, the smallest covering 88 N m")
    assert lines["toe"].endswith("# velocity: DM4310 (--motor toe=DM4310), effort too")
    assert "no preset covers 900 N m; velocity: bar's default" in lines["big"]
    out.write_text(text)
    joints = {j.name: j for j in load_config(out).config.robot.joints}
    assert joints["hip"].velocity_limit == 32.0 and joints["toe"].effort_limit == 10.0


def test_bar_init_prints_where_the_velocity_limits_came_from(arm: Path, tmp_path: Path) -> None:
    from bar.cli.main import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["init", "--from-mjcf", str(arm), "-o", str(tmp_path / "arm.yaml"),
                     "--motor", "toe=DM4310"])
    assert code == 0, out.getvalue()
    assert ("velocity limits: 1 from --motor, 3 from a motor preset matched by effort, "
            "2 from bar's default") in out.getvalue()
