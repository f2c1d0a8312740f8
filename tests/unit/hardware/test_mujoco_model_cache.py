"""Compiled models are cached per process, but each caller gets its own copy."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from bar.control import JointLimits
from bar.hardware.mujoco_model import load_model

ARM = """<mujoco><worldbody><body name="base"><joint name="a" type="hinge"/>
<geom type="capsule" fromto="0 0 0 0 0 {length}" size="0.02"/></body></worldbody></mujoco>"""
JOINTS = [JointLimits("a", -1.0, 1.0, 10.0, 5.0, 500.0, 50.0)]


def test_a_second_load_is_a_private_copy(tmp_path: Path) -> None:
    path = tmp_path / "arm.xml"
    path.write_text(ARM.format(length=0.3))
    first = load_model(path, JOINTS, "fixed")
    second = load_model(path, JOINTS, "fixed")
    assert first.model is not second.model
    first.model.actuator_biasprm[0, 1] = -123.0  # what MujocoHardware.write does
    assert second.model.actuator_biasprm[0, 1] == 0.0
    np.testing.assert_array_equal(first.qpos_index, second.qpos_index)


def test_a_changed_file_is_compiled_again(tmp_path: Path) -> None:
    path = tmp_path / "arm.xml"
    path.write_text(ARM.format(length=0.3))
    before = load_model(path, JOINTS, "fixed").model.geom_size[0, 1]
    path.write_text(ARM.format(length=0.5))
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))
    after = load_model(path, JOINTS, "fixed").model.geom_size[0, 1]
    assert before != after


def test_other_arguments_are_other_models(tmp_path: Path) -> None:
    path = tmp_path / "arm.xml"
    path.write_text(ARM.format(length=0.3))
    assert load_model(path, JOINTS, "fixed").model.opt.timestep == 0.002
    assert load_model(path, JOINTS, "fixed", timestep=0.001).model.opt.timestep == 0.001
