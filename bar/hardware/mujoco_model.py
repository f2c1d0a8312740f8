"""Load an MJCF model for bar: match joints by name, fit the base, install MIT actuators.

The model's own actuators are replaced by one ``general`` actuator per robot joint whose
affine bias makes MuJoCo itself apply the MIT law at every physics step:

    force = ctrl + bias1 · q + bias2 · dq,   ctrl = kp q* + kd dq* + tau_ff,
    bias1 = −kp, bias2 = −kd,   clamped to ±effort_limit

which is exactly tau = kp (q* − q) + kd (dq* − dq) + tau_ff, evaluated with the q and dq of
every step (and, with the implicit integrators, with the damping term treated implicitly).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from bar.control.limits import JointLimits
from bar.errors import HardwareError

ACTUATED_JOINTS = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)


class ModelError(HardwareError):
    """An MJCF model that cannot drive this robot (does not compile, joints missing, ...)."""


@dataclass
class LoadedModel:
    """A compiled model with index arrays mapping robot joints to MuJoCo addresses."""

    model: mujoco.MjModel
    qpos_index: NDArray[np.intp]
    dof_index: NDArray[np.intp]
    floating: bool
    base_body: str


def load_spec(path: Path) -> mujoco.MjSpec:
    """Parse an MJCF file; a clear :class:`ModelError` if it is missing or invalid."""
    if not path.is_file():
        raise ModelError(f"MuJoCo model {path} does not exist")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # mujoco raises ValueError with the parser's message
        raise ModelError(f"MuJoCo model {path} cannot be read: {exc}") from None


def model_joint_names(spec: mujoco.MjSpec) -> list[str]:
    """Hinge and slide joints of an MJCF spec, in tree order."""
    return [j.name for j in spec.joints if j.type in ACTUATED_JOINTS]


def root_body(spec: mujoco.MjSpec, name: str | None) -> mujoco.MjsBody:
    """The base body: ``name``, or the first body under the world that has joints below it."""
    if name is not None:
        body = spec.body(name)
        if body is None:
            known = [b.name for b in spec.bodies if b.name][:20]
            raise ModelError(f"base body {name!r} is not in the model; bodies: {known}")
        return body
    for body in spec.worldbody.bodies:
        if body.find_all(mujoco.mjtObj.mjOBJ_JOINT):
            return body
    raise ModelError("the model has no body with joints under <worldbody>")


def load_model(
    path: Path,
    joints: Sequence[JointLimits],
    base: str,
    base_body: str | None = None,
    timestep: float | None = None,
) -> LoadedModel:
    """Compile ``path`` for a robot whose joints are ``joints`` (matched by name)."""
    spec = load_spec(path)
    names = model_joint_names(spec)
    wanted = [j.name for j in joints]
    missing = [n for n in wanted if n not in names]
    if missing:
        extra = [n for n in names if n not in wanted]
        raise ModelError(
            f"{len(missing)} joint(s) of the robot are not hinge/slide joints of {path.name}: "
            f"{missing}; joints of the model not in the robot: {extra}"
        )
    body = root_body(spec, base_body)
    has_free = any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in spec.joints)
    if base == "floating" and not has_free:
        body.add_freejoint()
    elif base == "fixed" and has_free:
        for j in list(spec.joints):
            if j.type == mujoco.mjtJoint.mjJNT_FREE:
                spec.delete(j)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for lim in joints:
        act = spec.add_actuator()
        act.name = f"bar_mit_{lim.name}"
        act.target = lim.name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        gain = np.zeros(10)
        gain[0] = 1.0
        act.gainprm = gain
        act.biasprm = np.zeros(10)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-lim.effort_max, lim.effort_max])
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    if timestep is not None:
        spec.option.timestep = timestep
    try:
        model = spec.compile()
    except Exception as exc:
        raise ModelError(f"MuJoCo model {path} does not compile: {exc}") from None
    qpos = np.array([model.joint(n).qposadr[0] for n in wanted], dtype=np.intp)
    dof = np.array([model.joint(n).dofadr[0] for n in wanted], dtype=np.intp)
    return LoadedModel(model, qpos, dof, base == "floating", body.name)
