"""Load an MJCF model for bar: match joints by name, fit the base, install MIT actuators.

The model's own actuators are replaced by one ``general`` actuator per robot joint whose
affine bias makes MuJoCo itself apply the MIT law at every physics step:

    force = ctrl + bias1 · q + bias2 · dq,   ctrl = kp q* + kd dq* + tau_ff,
    bias1 = −kp, bias2 = −kd,   clamped to ±effort_limit

which is exactly tau = kp (q* − q) + kd (dq* − dq) + tau_ff, evaluated with the q and dq of
every step (and, with the implicit integrators, with the damping term treated implicitly).

Changing the base (removing the model's free joint for ``fixed``, adding one for
``floating``) rewrites every keyframe to the new ``qpos``/``qvel`` layout, and keyframe
controls and activations are dropped (the model's actuators are replaced), so the model
always compiles with its keyframes. A ``support`` adds a weld (equality constraint) from
the base body to the world, active at start; see :mod:`bar.hardware.mujoco_support`.
"""

from __future__ import annotations

import copy
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, replace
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
    support_id: int | None = None
    """The support weld's equality id, when one was added."""


SUPPORT_NAME = "bar_support"
INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
}
"""``hardware.integrator`` values (MJCF's spelling) and MuJoCo's integrators."""


def load_spec(path: Path) -> mujoco.MjSpec:
    """Parse an MJCF (or URDF) file; a clear :class:`ModelError` if it is missing or invalid."""
    if not path.is_file():
        raise ModelError(f"MuJoCo model {path} does not exist")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # mujoco raises ValueError with the parser's message
        raise ModelError(f"MuJoCo model {path} cannot be read: {exc}{_hint(path)}") from None
    # MuJoCo's URDF reader fuses bodies without joints into their parents (the root link into
    # the world); bar needs the base body to stay, so that it can be fixed, floated or held.
    spec.compiler.fusestatic = False
    return spec


def _hint(path: Path) -> str:
    if path.suffix.lower() == ".urdf" and "package://" in path.read_text(errors="replace"):
        return (" (the URDF names meshes by package:// paths, which MuJoCo cannot resolve: "
                "make them relative to the URDF file, or convert it to MJCF first)")
    return ""


def compile_spec(spec: mujoco.MjSpec, path: Path) -> mujoco.MjModel:
    """Compile ``spec``; a clear :class:`ModelError` naming ``path`` if it does not."""
    try:
        return spec.compile()
    except Exception as exc:
        raise ModelError(f"MuJoCo model {path} does not compile: {exc}{_hint(path)}") from None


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


_COMPILED: OrderedDict[tuple[object, ...], LoadedModel] = OrderedDict()
CACHE_SIZE = 4
"""Compiled models kept per process: ``bar sim`` and ``bar init`` compile the same model for
``bar validate``'s check and again to run it; a model with meshes takes seconds (MuJoCo
processes every mesh at each compile), a copy a fraction of that."""


def load_model(
    path: Path,
    joints: Sequence[JointLimits],
    base: str,
    base_body: str | None = None,
    timestep: float | None = None,
    support: bool = False,
    integrator: str | None = None,
) -> LoadedModel:
    """Compile ``path`` for a robot whose joints are ``joints`` (matched by name).

    The result is a private copy: a model compiled for the same file (unchanged since: its
    size and modification time) and the same arguments is copied from a small cache.
    """
    try:
        stat = path.stat()
        key: tuple[object, ...] | None = (
            str(path.resolve()), stat.st_mtime_ns, stat.st_size,
            tuple((j.name, j.effort_max) for j in joints), base, base_body, timestep, support,
            integrator)
    except OSError:
        key = None  # load_spec says what is wrong with the path
    if key is not None and key in _COMPILED:
        _COMPILED.move_to_end(key)
        return _copy(_COMPILED[key])
    loaded = _load_model(path, joints, base, base_body, timestep, support, integrator)
    if key is not None:
        _COMPILED[key] = _copy(loaded)
        while len(_COMPILED) > CACHE_SIZE:
            _COMPILED.popitem(last=False)
    return loaded


def _copy(loaded: LoadedModel) -> LoadedModel:
    return replace(loaded, model=copy.copy(loaded.model), qpos_index=loaded.qpos_index.copy(),
                   dof_index=loaded.dof_index.copy())


def _load_model(
    path: Path,
    joints: Sequence[JointLimits],
    base: str,
    base_body: str | None,
    timestep: float | None,
    support: bool,
    integrator: str | None,
) -> LoadedModel:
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
    # The model's actuators go first: keyframe controls go with them, and MuJoCo (4.0)
    # silently keeps actuators deleted after a keyframe's qpos has been rewritten.
    for key in spec.keys:
        key.ctrl = []
        key.act = []
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    set_base(spec, body, base, path)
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
    if support:
        if base != "floating":
            raise ModelError("hardware.support holds a floating base; this robot's base is "
                             "fixed (set hardware.base: floating, or remove the support)")
        weld = spec.add_equality()
        weld.name = SUPPORT_NAME
        weld.type = mujoco.mjtEq.mjEQ_WELD
        weld.objtype = mujoco.mjtObj.mjOBJ_BODY
        weld.name1 = body.name
        weld.name2 = "world"
        weld.active = True
    if timestep is not None:
        spec.option.timestep = timestep
    if integrator is not None:
        spec.option.integrator = INTEGRATORS[integrator]
    model = compile_spec(spec, path)
    if model.nu != len(joints):  # the MIT actuators must be the only ones
        raise ModelError(f"{path}: {model.nu} actuators after replacing the model's, expected "
                         f"{len(joints)} (please report this as a bar bug)")
    qpos = np.array([model.joint(n).qposadr[0] for n in wanted], dtype=np.intp)
    dof = np.array([model.joint(n).dofadr[0] for n in wanted], dtype=np.intp)
    support_id = model.equality(SUPPORT_NAME).id if support else None
    return LoadedModel(model, qpos, dof, base == "floating", body.name, support_id)


def _free_joints(spec: mujoco.MjSpec) -> list[mujoco.MjsJoint]:
    return [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]


def set_base(spec: mujoco.MjSpec, body: mujoco.MjsBody, base: str, path: Path) -> None:
    """Make ``body`` floating (add a free joint) or fixed (remove free joints), keyframes too.

    Keyframes are rewritten from the compiled original, so that partial ones (shorter than
    ``nq``) are filled the way MuJoCo fills them; a free joint added to the base starts at
    the body's pose in the file.
    """
    free = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
    add = base == "floating" and not free
    remove = base == "fixed" and bool(free)
    keys: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    if spec.keys and (add or remove):  # an unchanged base keeps its keyframes as they are
        original = compile_spec(spec, path)
        keep_q = np.ones(original.nq, dtype=bool)
        keep_v = np.ones(original.nv, dtype=bool)
        for j in range(original.njnt):
            if remove and int(original.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):
                q0, v0 = int(original.jnt_qposadr[j]), int(original.jnt_dofadr[j])
                keep_q[q0:q0 + 7] = False
                keep_v[v0:v0 + 6] = False
        # The base is the first body with joints, so an added free joint comes first.
        pose = np.r_[np.asarray(body.pos, dtype=float), np.asarray(body.quat, dtype=float)]
        for k in range(len(spec.keys)):
            qpos, qvel = original.key_qpos[k][keep_q], original.key_qvel[k][keep_v]
            if add:
                qpos, qvel = np.r_[pose, qpos], np.r_[np.zeros(6), qvel]
            keys.append((qpos, qvel))
    # Joints first: MuJoCo checks keyframe sizes when the spec changes.
    if add:
        body.add_freejoint()
    elif remove:
        for j in free:
            spec.delete(j)
    for key, (qpos, qvel) in zip(spec.keys if keys else [], keys, strict=True):
        key.qpos = qpos.tolist()
        key.qvel = qvel.tolist()
