"""Integration tests for the bar_lite MJCF model (configs/models/bar_lite.xml)."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

MODEL_PATH = Path(__file__).resolve().parents[2] / "configs/models/bar_lite.xml"

# Command order of the robot; the MJCF joint/actuator order must match it exactly.
JOINT_NAMES = [
    "left_hip_pitch",
    "left_hip_roll",
    "left_hip_yaw",
    "left_knee",
    "left_ankle_pitch",
    "left_ankle_roll",
    "right_hip_pitch",
    "right_hip_roll",
    "right_hip_yaw",
    "right_knee",
    "right_ankle_pitch",
    "right_ankle_roll",
    "waist_yaw",
    "left_shoulder_pitch",
    "left_shoulder_roll",
    "left_shoulder_yaw",
    "left_elbow",
    "left_wrist_roll",
    "right_shoulder_pitch",
    "right_shoulder_roll",
    "right_shoulder_yaw",
    "right_elbow",
    "right_wrist_roll",
]

# Left-side (and waist) specification: (range [rad], effort limit [N m]).
LEFT_SPEC = {
    "hip_pitch": ((-2.5, 1.6), 88.0),
    "hip_roll": ((-0.5, 2.5), 88.0),
    "hip_yaw": ((-2.7, 2.7), 88.0),
    "knee": ((-0.09, 2.8), 139.0),
    "ankle_pitch": ((-0.87, 0.52), 50.0),
    "ankle_roll": ((-0.26, 0.26), 50.0),
    "shoulder_pitch": ((-3.0, 2.6), 25.0),
    "shoulder_roll": ((-1.5, 2.2), 25.0),
    "shoulder_yaw": ((-2.6, 2.6), 25.0),
    "elbow": ((-0.2, 2.4), 25.0),
    "wrist_roll": ((-1.9, 1.9), 25.0),
}
WAIST_SPEC = ((-2.6, 2.6), 88.0)

AXIS_X, AXIS_Y, AXIS_Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)


def _axis_for(name):
    if name.endswith("_elbow"):
        return (0.0, -1.0, 0.0)  # positive = flexion from the hanging pose
    if name.endswith("_wrist_roll"):
        return AXIS_Z  # about the hanging forearm
    if name.endswith("_roll"):
        return AXIS_X
    if name.endswith("_yaw"):
        return AXIS_Z
    assert name.endswith(("_pitch", "_knee", "_elbow")), name
    return AXIS_Y


def _expected(name):
    """Expected (axis, range, effort) for a joint, derived from the left-side spec.

    Right side: roll/yaw ranges mirror ([a, b] -> [-b, -a]); pitch/knee/elbow are equal.
    """
    if name == "waist_yaw":
        rng, effort = WAIST_SPEC
        return AXIS_Z, rng, effort
    side, key = name.split("_", 1)
    rng, effort = LEFT_SPEC[key]
    if side == "right" and name.endswith(("_roll", "_yaw")):
        rng = (-rng[1], -rng[0])
    return _axis_for(name), rng, effort


def _mirror_name(name):
    if name.startswith("left_"):
        return "right_" + name[len("left_") :]
    if name.startswith("right_"):
        return "left_" + name[len("right_") :]
    return None


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def _floating_spec():
    spec = mujoco.MjSpec.from_file(str(MODEL_PATH))
    spec.body("pelvis").add_freejoint()
    return spec


def test_model_file_exists_and_compiles(model):
    assert MODEL_PATH.is_file()
    assert model.nq == 23
    assert model.nv == 23
    assert model.nu == 23


def test_physics_options_are_1khz_with_default_gravity(model):
    assert model.opt.timestep == pytest.approx(0.001)
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])


def test_joint_names_are_exactly_the_command_order(model):
    names = [model.joint(i).name for i in range(model.njnt)]
    assert names == JOINT_NAMES
    # qpos/dof addresses follow the same order, one slot per joint.
    assert list(model.jnt_qposadr) == list(range(23))
    assert list(model.jnt_dofadr) == list(range(23))


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_each_joint_is_a_limited_hinge_with_stated_axis_and_range(model, name):
    axis, rng, effort = _expected(name)
    j = model.joint(name)
    assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
    np.testing.assert_allclose(j.axis, axis)
    assert bool(j.limited[0])
    np.testing.assert_allclose(j.range, rng)
    assert bool(model.jnt_actfrclimited[j.id])
    np.testing.assert_allclose(model.jnt_actfrcrange[j.id], (-effort, effort))


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_joint_dynamics_are_quasi_direct_drive_plausible(model, name):
    dof = model.joint(name).dofadr[0]
    assert 0.01 <= model.dof_armature[dof] <= 0.05
    assert 0.3 <= model.dof_damping[dof] <= 1.0
    assert 0.0 < model.dof_frictionloss[dof] <= 0.2


def test_hip_and_knee_armature_exceeds_arm_armature(model):
    def arm(name):
        return model.dof_armature[model.joint(name).dofadr[0]]

    for big in ("left_hip_pitch", "left_hip_roll", "left_knee"):
        for small in ("left_shoulder_pitch", "left_elbow", "left_wrist_roll"):
            assert arm(big) > arm(small)


def test_left_right_joint_ranges_are_mirror_symmetric(model):
    for name in JOINT_NAMES:
        if not name.startswith("left_"):
            continue
        left, right = model.joint(name), model.joint(_mirror_name(name))
        np.testing.assert_allclose(left.axis, right.axis)
        if name.endswith(("_roll", "_yaw")):
            np.testing.assert_allclose(right.range, -left.range[::-1])
        else:
            np.testing.assert_allclose(right.range, left.range)
        for attr in ("dof_armature", "dof_damping", "dof_frictionloss"):
            values = getattr(model, attr)
            assert values[left.dofadr[0]] == values[right.dofadr[0]], attr


def test_left_right_bodies_are_mirrored_in_y(model):
    flip = np.array([1.0, -1.0, 1.0])
    pairs = 0
    for b in range(model.nbody):
        name = model.body(b).name
        if not name.startswith("left_"):
            continue
        r = model.body(_mirror_name(name)).id
        np.testing.assert_allclose(model.body_pos[r], model.body_pos[b] * flip, err_msg=name)
        np.testing.assert_allclose(model.body_ipos[r], model.body_ipos[b] * flip, err_msg=name)
        assert model.body_mass[r] == pytest.approx(model.body_mass[b]), name
        np.testing.assert_allclose(model.body_inertia[r], model.body_inertia[b], err_msg=name)
        pairs += 1
    assert pairs == 11  # 6 leg links + 5 arm links per side

    # Same check in the world frame at the zero pose, for bodies and geoms.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for name in [model.body(b).name for b in range(model.nbody)]:
        if name.startswith("left_"):
            np.testing.assert_allclose(
                data.body(_mirror_name(name)).xpos, data.body(name).xpos * flip, atol=1e-12
            )
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.startswith("left_"):
            other = model.geom(_mirror_name(name))
            np.testing.assert_allclose(
                data.geom_xpos[other.id], data.geom_xpos[g] * flip, atol=1e-12
            )
            np.testing.assert_allclose(other.size, model.geom(g).size)


def test_imu_site_is_on_pelvis_and_imu_sensors_exist(model):
    site = model.site("imu")
    assert site.bodyid[0] == model.body("pelvis").id

    quat = model.sensor("imu_quat")
    assert quat.type[0] == mujoco.mjtSensor.mjSENS_FRAMEQUAT
    assert quat.objtype[0] == mujoco.mjtObj.mjOBJ_SITE
    assert quat.objid[0] == site.id
    assert quat.dim[0] == 4

    gyro = model.sensor("imu_gyro")
    assert gyro.type[0] == mujoco.mjtSensor.mjSENS_GYRO
    assert gyro.objid[0] == site.id

    acc = model.sensor("imu_acc")
    assert acc.type[0] == mujoco.mjtSensor.mjSENS_ACCELEROMETER
    assert acc.objid[0] == site.id


def test_imu_reads_upright_and_gravity_at_rest(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.sensor("imu_quat").data, [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(data.sensor("imu_gyro").data, 0.0, atol=1e-12)
    # Accelerometer measures the reaction to gravity: +g along z for a fixed pelvis.
    np.testing.assert_allclose(data.sensor("imu_acc").data, [0.0, 0.0, 9.81], atol=1e-9)


def test_actuators_are_unit_gear_motors_matching_joints_with_effort_ctrlrange(model):
    assert model.nu == len(JOINT_NAMES)
    for i, name in enumerate(JOINT_NAMES):
        act = model.actuator(i)
        assert act.name == name
        assert act.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert act.trnid[0] == model.joint(name).id
        # motor == direct torque: gain 1, no bias, no activation dynamics.
        assert act.dyntype[0] == mujoco.mjtDyn.mjDYN_NONE
        assert act.gaintype[0] == mujoco.mjtGain.mjGAIN_FIXED
        assert act.biastype[0] == mujoco.mjtBias.mjBIAS_NONE
        assert act.gainprm[0] == 1.0
        np.testing.assert_allclose(act.gear, [1, 0, 0, 0, 0, 0])
        assert bool(act.ctrllimited[0])
        effort = _expected(name)[2]
        np.testing.assert_allclose(act.ctrlrange, (-effort, effort))


def test_fixed_base_hangs_with_feet_about_5cm_above_floor(model):
    # Fixed base: no free joint anywhere, pelvis welded to the world.
    assert mujoco.mjtJoint.mjJNT_FREE not in set(model.jnt_type)
    pelvis = model.body("pelvis")
    assert pelvis.parentid[0] == 0
    assert pelvis.jntnum[0] == 0

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    floor = model.geom("floor").id
    for foot in ("left_foot", "right_foot"):
        g = model.geom(foot).id
        assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        sole_z = data.geom_xpos[g][2] - model.geom_size[g][2]
        assert sole_z == pytest.approx(0.05, abs=0.01), foot
    # Every robot geom is above the floor and nothing is in contact at the zero pose.
    robot_geoms = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] > 0
        and g != floor
        and model.body(model.geom_bodyid[g]).name != "stand"
    ]
    assert all(data.geom_xpos[g][2] > 0.05 for g in robot_geoms)
    assert data.ncon == 0


def test_zero_pose_is_upright_standing_with_arms_hanging(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for side in ("left", "right"):
        hip = data.body(f"{side}_hip_yaw_link").xpos
        knee = data.body(f"{side}_knee_link").xpos
        ankle = data.body(f"{side}_ankle_roll_link").xpos
        # Legs straight down: hip, knee and ankle share x and y.
        np.testing.assert_allclose(knee[:2], hip[:2], atol=1e-12)
        np.testing.assert_allclose(ankle[:2], hip[:2], atol=1e-12)
        assert hip[2] > knee[2] > ankle[2]
        shoulder = data.body(f"{side}_shoulder_yaw_link").xpos
        elbow = data.body(f"{side}_elbow_link").xpos
        wrist = data.body(f"{side}_wrist_roll_link").xpos
        # Arms hanging at the sides, outside the torso.
        np.testing.assert_allclose(elbow[:2], shoulder[:2], atol=1e-12)
        np.testing.assert_allclose(wrist[:2], shoulder[:2], atol=1e-12)
        assert shoulder[2] > elbow[2] > wrist[2]
        assert abs(shoulder[1]) > model.geom("torso").size[1]


def test_mass_and_height_are_small_humanoid_scale(model):
    total_mass = model.body_subtreemass[model.body("pelvis").id]
    assert 25.0 <= total_mass <= 35.0
    robot_bodies = model.body_rootid == model.body("pelvis").id
    assert np.all(model.body_mass[robot_bodies] > 0.0)
    assert model.body_mass[model.body("stand").id] == 0.0  # visual-only stand

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    head = model.geom("head")
    top = data.geom_xpos[head.id][2] + head.size[0]
    sole = data.geom_xpos[model.geom("left_foot").id][2] - model.geom("left_foot").size[2]
    assert top - sole == pytest.approx(1.2, abs=0.1)


def test_home_keyframe_is_zero_pose(model):
    key = model.key("home")
    np.testing.assert_array_equal(key.qpos, np.zeros(23))
    np.testing.assert_array_equal(key.ctrl, np.zeros(23))


def test_floating_variant_compiles_with_freejoint_on_pelvis():
    spec = _floating_spec()
    floating = spec.compile()
    assert floating.nq == 7 + 23
    assert floating.nv == 6 + 23
    assert floating.nu == 23
    assert floating.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert floating.jnt_bodyid[0] == floating.body("pelvis").id
    # The 23 actuated hinges keep the command order after the free joint.
    assert [floating.joint(i).name for i in range(1, floating.njnt)] == JOINT_NAMES
    assert [floating.actuator(i).name for i in range(floating.nu)] == JOINT_NAMES
    # The home key stays valid: free joint at the authored pelvis pose, joints at zero.
    np.testing.assert_allclose(floating.key("home").qpos[:7], [0, 0, 0.775, 1, 0, 0, 0])
    np.testing.assert_array_equal(floating.key("home").qpos[7:], np.zeros(23))


def test_floating_variant_can_drop_the_stand_and_settle_on_its_feet():
    spec = _floating_spec()
    spec.delete(spec.body("stand"))
    floating = spec.compile()
    data = mujoco.MjData(floating)
    mujoco.mj_resetDataKeyframe(floating, data, floating.key("home").id)
    for _ in range(500):  # 0.5 s: fall 5 cm onto the feet
        mujoco.mj_step(floating, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    touching = {
        floating.geom(data.contact.geom[i][j]).name for i in range(data.ncon) for j in range(2)
    }
    assert {"floor", "left_foot", "right_foot"} <= touching
    assert data.qpos[2] == pytest.approx(0.725, abs=0.02)


def test_fixed_variant_stays_finite_for_2s_with_zero_control(model):
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.0
    steps = round(2.0 / model.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    assert data.time == pytest.approx(2.0)
    assert np.all(np.isfinite(data.qpos))
    assert np.all(np.isfinite(data.qvel))
    assert np.all(np.isfinite(data.sensordata))
    assert np.max(np.abs(data.qvel)) < 1.0  # settled, nothing blew up
    # Joints stay (within solver softness) inside their limits.
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    assert np.all(data.qpos >= lo - 0.02) and np.all(data.qpos <= hi + 0.02)
