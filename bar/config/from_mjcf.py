"""``bar init --from-mjcf``: a starting robot file for any MJCF model.

Joints: the model's hinge and slide joints in tree order. Limits: the joint ranges (±π rad
or ±1 m where a joint is unlimited), efforts from the actuators' force ranges times their
gear (or the joints' ``actuatorfrcrange``, else ``default_effort``). Velocities, per joint:
a motor named for it (``--motor [JOINTS=]PRESET``, a preset or a family of
:mod:`bar.hardware.motor_presets`), else a URDF's ``<limit velocity>`` (MuJoCo's URDF reader
drops them), else the preset matched by the joint's effort (the smallest whose peak torque
covers it, :func:`~bar.hardware.motor_presets.match_preset`), else ``default_velocity``;
the generated file says which for each joint.

Gains come from the model's position actuators where it has them (K_p = kp·gear²,
K_d = kv·gear² at the joint). Elsewhere they are chosen from each joint's own inertia so
that any model is stable from the first run: natural frequency
ω = min(2π·``stance_hz``, 0.25 / timestep) and critical damping, K_p = I ω², K_d = 2 I ω
with I the joint's diagonal mass-matrix entry plus armature at the reference pose — then
capped so that K_p · 1 rad stays within twice the effort limit. The gain limits are bar's
defaults (the MIT motors' kp range, 500), raised to the file's own gains where higher.
A model on MuJoCo's Euler integrator is switched to implicitfast (Euler integrates the MIT
damping explicitly). Standby goes to the model's standing pose over 3 s: a keyframe
(``--keyframe NAME``; by default the one named home, stand or standing, else the first),
or the reference pose (``qpos0``) when the model has none — clipped inside the joint limits,
and the joints that had to be moved are reported. The simulation starts from the same
keyframe. A floating base gets a support (``hardware.support``) that holds it until
released, and a model without a floor under a floating base is reported. The statechart is
bar's, copied next to the robot file so it can be edited.
"""

from __future__ import annotations

import fnmatch
import math
import os
import shutil
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import mujoco

from bar.hardware.motor_presets import MotorPreset, known_names, match_preset, presets_named
from bar.hardware.mujoco_imu import find_imu
from bar.hardware.mujoco_model import ACTUATED_JOINTS, compile_spec, load_spec, root_body

SHIPPED_CHART = Path(__file__).resolve().parents[2] / "statecharts" / "mode_manager.yaml"
STIFFNESS_LIMIT = 500.0
"""N m/rad: the K_p range every MIT-mode motor preset of bar encodes (AK, DM, Mini Cheetah),
and bar's default ``robot.stiffness_limit``."""
DAMPING_LIMIT = 50.0
"""N m s/rad: bar's default ``robot.damping_limit``."""
STANDING_KEYFRAMES = ("home", "stand", "standing")
"""Keyframe names taken as the standing pose, in this order (case-insensitive)."""


@dataclass
class JointInfo:
    """What bar init learned about one joint of the model."""

    name: str
    lower: float
    upper: float
    effort: float
    velocity: float
    reference: float
    stiffness: float
    damping: float
    gains_from: str = "inertia"
    """``actuator`` (the model's position actuator's kp, kv) or ``inertia``."""
    velocity_from: str = "default"
    """``motor`` (named by ``--motor``), ``urdf`` (the URDF's ``<limit velocity>``),
    ``preset`` (matched by the effort) or ``default``."""
    velocity_note: str = ""
    """Where the velocity limit came from, for the robot file's comment."""


@dataclass
class ModelInfo:
    """What bar init learned about a model."""

    joints: list[JointInfo]
    floating: bool
    timestep: float
    keyframe: str | None = None
    """The keyframe the standby pose (and the simulation's start) comes from."""
    keyframes: list[str] = field(default_factory=list)
    clamped: list[str] = field(default_factory=list)
    """Joints whose pose in the keyframe (or qpos0) was outside their range."""
    has_floor: bool = True
    """Whether there is any geometry outside the robot (a floor to stand on)."""
    euler: bool = False
    """The model integrates with Euler: bar init switches it to implicitfast."""
    imu: str = ""
    """Which of the model's sensors are the IMU (for bar init's report)."""


def choose_keyframe(model: mujoco.MjModel, wanted: str | None, path: Path) -> str | None:
    """``wanted``, else the first named like :data:`STANDING_KEYFRAMES`, else the first."""
    names = [model.key(k).name for k in range(model.nkey)]
    if wanted is not None:
        if wanted not in names:
            raise ValueError(f"--keyframe {wanted}: {path} has no keyframe of that name; its "
                             f"keyframes: {names or 'none'}")
        return wanted
    for preferred in STANDING_KEYFRAMES:
        for name in names:
            if name.lower() == preferred:
                return name
    for name in names:
        if any(p in name.lower() for p in STANDING_KEYFRAMES):
            return name
    # An unnamed keyframe cannot be named in the robot file: fall back to qpos0.
    return names[0] if names and names[0] else None


def _has_floor(model: mujoco.MjModel) -> bool:
    """Whether any geometry is not part of a moving body tree (floor, terrain, a table)."""
    moving = {int(model.body_rootid[int(model.jnt_bodyid[j])]) for j in range(model.njnt)}
    return any(int(model.body_rootid[int(b)]) not in moving for b in model.geom_bodyid)


def _efforts(model: mujoco.MjModel) -> dict[int, float]:
    """The joints' effort limits the model states (N m or N at the joint), by joint id."""
    out: dict[int, float] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            continue
        j = int(model.actuator_trnid[a, 0])
        gear = abs(float(model.actuator_gear[a, 0])) or 1.0
        if model.actuator_forcelimited[a]:  # the actuator's force; the joint gets gear times it
            lo, hi = model.actuator_forcerange[a]
            effort = max(abs(lo), abs(hi)) * gear
        elif (model.actuator_ctrllimited[a] and model.actuator_biastype[a] == 0
              and model.actuator_gaintype[a] == 0):
            lo, hi = model.actuator_ctrlrange[a]
            effort = max(abs(lo), abs(hi)) * gear * abs(float(model.actuator_gainprm[a, 0]))
        else:
            continue
        if effort > 0:
            out[j] = max(out.get(j, 0.0), float(effort))
    for j in range(model.njnt):
        if j not in out and model.jnt_actfrclimited[j]:
            lo, hi = model.jnt_actfrcrange[j]
            if max(abs(lo), abs(hi)) > 0:
                out[j] = float(max(abs(lo), abs(hi)))
    return out


def _actuator_gains(model: mujoco.MjModel) -> dict[int, tuple[float, float]]:
    """K_p, K_d at the joint of each joint's position actuator (a servo: gain = −bias₁ > 0).

    An actuator on a joint with gear g applies g·(gain·ctrl + bias₁·g·q + bias₂·g·dq), so at
    the joint K_p = −bias₁·g² and K_d = −bias₂·g² (MuJoCo resolves ``dampratio`` into bias₂).
    """
    out: dict[int, tuple[float, float]] = {}
    for a in range(model.nu):
        if (int(model.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT)
                or int(model.actuator_gaintype[a]) != int(mujoco.mjtGain.mjGAIN_FIXED)
                or int(model.actuator_biastype[a]) != int(mujoco.mjtBias.mjBIAS_AFFINE)):
            continue
        gain, bias_q, bias_v = (float(model.actuator_gainprm[a, 0]),
                                float(model.actuator_biasprm[a, 1]),
                                float(model.actuator_biasprm[a, 2]))
        if gain <= 0 or not math.isclose(-bias_q, gain, rel_tol=1e-6) or bias_v > 0:
            continue
        g2 = float(model.actuator_gear[a, 0]) ** 2
        out[int(model.actuator_trnid[a, 0])] = (gain * g2, -bias_v * g2)
    return out


def urdf_velocity_limits(path: Path) -> dict[str, float]:
    """The URDF's ``<limit velocity>`` per joint (MuJoCo's URDF reader drops them)."""
    if path.suffix.lower() != ".urdf":
        return {}
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError):
        return {}  # MuJoCo has read it already; a file it could read but this cannot: none
    out: dict[str, float] = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        try:
            velocity = float(limit.get("velocity", "0")) if limit is not None else 0.0
        except ValueError:
            continue
        if velocity > 0 and joint.get("name"):
            out[str(joint.get("name"))] = velocity
    return out


@dataclass(frozen=True)
class MotorChoice:
    """One ``--motor``: a preset or a family for the joints matching ``pattern`` (all: None)."""

    name: str
    pattern: str | None = None
    presets: tuple[MotorPreset, ...] = ()

    def __str__(self) -> str:
        return self.name if self.pattern is None else f"{self.pattern}={self.name}"


def parse_motor_choices(values: Iterable[str]) -> list[MotorChoice]:
    """``--motor PRESET`` or ``--motor JOINTS=PRESET`` (a glob over joint names); a family
    name (``damiao``, ``unitree_g1``) instead of a preset matches within the family."""
    out: list[MotorChoice] = []
    for raw in values:
        pattern, sep, name = raw.rpartition("=")
        name = name.strip()
        presets = presets_named(name)
        if presets is None:
            from bar.suggest import closest

            hint = closest(name, known_names())
            raise ValueError(f"--motor {raw}: unknown motor preset {name!r}"
                             + (f"; did you mean {hint!r}?" if hint else "")
                             + " (docs/hardware.md lists them)")
        if sep and not pattern.strip():
            raise ValueError(f"--motor {raw}: nothing before '='; use JOINTS=PRESET, where "
                             "JOINTS is a joint name or a pattern such as 'left_knee*'")
        out.append(MotorChoice(name, pattern.strip() if sep else None, presets))
    return out


def _chosen(name: str, choices: Sequence[MotorChoice]) -> MotorChoice | None:
    """The ``--motor`` that applies to joint ``name``: the last one naming it, else the last
    one for every joint."""
    for choice in reversed(choices):
        if choice.pattern is not None and fnmatch.fnmatchcase(name, choice.pattern):
            return choice
    return next((c for c in reversed(choices) if c.pattern is None), None)


def _velocity_limit(name: str, hinge: bool, effort: float | None, urdf: float | None,
                    choice: MotorChoice | None, default: float
                    ) -> tuple[float, float | None, str, str]:
    """Velocity limit, effort (the preset's when the model has none), source and note."""
    unmatched = ""
    if choice is not None and hinge:
        if len(choice.presets) == 1:
            preset = choice.presets[0]
            note = f"velocity: {preset.name} (--motor {choice})"
            if effort is None:
                return (preset.max_velocity, preset.peak_torque, "motor",
                        note + ", effort too")
            if preset.peak_torque < effort * (1 - 1e-9):
                note += f"; its {preset.peak_torque:g} N m is below the effort {effort:g}"
            return preset.max_velocity, effort, "motor", note
        found = match_preset(effort, choice.presets) if effort is not None else None
        if found is not None:
            return (found.max_velocity, effort, "motor",
                    f"velocity: {found.name} (--motor {choice}: smallest covering "
                    f"{effort:g} N m)")
        unmatched = (f"--motor {choice}: " + ("the model states no effort to match"
                     if effort is None else f"none covers {effort:g} N m") + "; ")
    if urdf is not None:
        return urdf, effort, "urdf", f"{unmatched}velocity: the URDF's"
    if hinge and not unmatched and effort is not None:
        found = match_preset(effort)
        if found is not None:
            return (found.max_velocity, effort, "preset",
                    f"velocity: preset {found.name}, the smallest covering {effort:g} N m")
    if unmatched:
        why = unmatched
    elif not hinge:
        why = "a slide joint, no preset; "
    elif effort is None:
        why = "no effort in the model to match a preset; "
    else:
        why = f"no preset covers {effort:g} N m; "
    return default, effort, "default", f"{why}velocity: bar's default"


def inspect_model(
    path: Path,
    default_effort: float = 100.0,
    default_velocity: float = 20.0,
    stance_hz: float = 10.0,
    keyframe: str | None = None,
    motors: Sequence[MotorChoice] = (),
) -> ModelInfo:
    """The joints of ``path``, its base, timestep, standing keyframe and floor.

    ``motors``: the ``--motor`` choices (:func:`parse_motor_choices`); a pattern that names
    no joint is refused.
    """
    spec = load_spec(path)
    model = compile_spec(spec, path)
    key = choose_keyframe(model, keyframe, path)
    pose = model.key(key).qpos if key is not None else model.qpos0
    clamped: list[str] = []
    efforts = _efforts(model)
    servo_gains = _actuator_gains(model)
    urdf_velocities = urdf_velocity_limits(path)
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    floating = any(int(model.jnt_type[j]) == free for j in range(model.njnt))
    dt = float(model.opt.timestep)
    omega_cap = 0.25 / dt
    joints: list[JointInfo] = []
    for j in range(model.njnt):
        kind = int(model.jnt_type[j])
        if kind not in {int(k) for k in ACTUATED_JOINTS}:
            continue
        hinge = kind == int(mujoco.mjtJoint.mjJNT_HINGE)
        if model.jnt_limited[j]:
            lower, upper = (float(x) for x in model.jnt_range[j])
        else:
            lower, upper = (-math.pi, math.pi) if hinge else (-1.0, 1.0)
        dof = int(model.jnt_dofadr[j])
        inertia = float(model.dof_M0[dof] + model.dof_armature[dof])
        inertia = max(inertia, 1e-6)
        omega = min(2 * math.pi * stance_hz, omega_cap)
        name = model.joint(j).name or f"joint_{j}"
        velocity, known_effort, velocity_from, velocity_note = _velocity_limit(
            name, hinge, efforts.get(j), urdf_velocities.get(name), _chosen(name, motors),
            default_velocity if hinge else default_velocity / 10)
        effort = known_effort if known_effort is not None else default_effort
        if j in servo_gains:  # the model's own servo, as its authors tuned it
            kp, kd = servo_gains[j]
            if kd <= 0:  # a servo with no kv relies on the joint's damping: damp it critically
                kd = 2.0 * math.sqrt(kp * inertia)
        else:
            kp = min(inertia * omega * omega, 2.0 * effort)
            kd = 2.0 * math.sqrt(kp * inertia)
        start = float(pose[int(model.jnt_qposadr[j])])
        margin = 0.02 * (upper - lower)
        ref = min(max(start, lower + margin), upper - margin)
        if not lower <= start <= upper:
            clamped.append(f"{name} {start:.4g} outside [{lower:.4g}, {upper:.4g}] → {ref:.4g}")
        joints.append(JointInfo(name, lower, upper, effort, velocity, ref, kp, kd,
                                "actuator" if j in servo_gains else "inertia",
                                velocity_from, velocity_note))
    for choice in motors:
        if choice.pattern is not None and not any(
                fnmatch.fnmatchcase(j.name, choice.pattern) for j in joints):
            raise ValueError(f"--motor {choice}: no joint of {path.name} is named like "
                             f"{choice.pattern!r}; its joints: "
                             f"{', '.join(j.name for j in joints)}")
    keys = [model.key(k).name for k in range(model.nkey)]
    euler = int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_EULER)
    base = root_body(spec, None)
    imu = find_imu(model, model.body(base.name).id).describe() if base.name else ""
    return ModelInfo(joints, floating, dt, key, keys, clamped, _has_floor(model), euler, imu)


def _round(x: float, digits: int = 4) -> float:
    if x == 0:
        return 0.0
    return float(f"{x:.{digits}g}")


def _vector(values: list[float]) -> str:
    return "[" + ", ".join(f"{_round(v):g}" for v in values) + "]"


def update_rate_for(timestep: float, wanted: float = 500.0) -> float:
    """The control rate nearest ``wanted`` that is a whole number of physics steps."""
    steps = max(1, round(1.0 / (wanted * timestep)))
    return 1.0 / (steps * timestep)


def robot_yaml(
    model_path: Path,
    out: Path,
    name: str,
    base: str = "auto",
    default_effort: float = 100.0,
    default_velocity: float = 20.0,
    keyframe: str | None = None,
    info: ModelInfo | None = None,
) -> tuple[str, Path]:
    """The robot file's text and the chart file it refers to (next to ``out``)."""
    if info is None:
        info = inspect_model(model_path, default_effort, default_velocity, keyframe=keyframe)
    joints = info.joints
    if not joints:
        raise ValueError(f"{model_path} has no hinge or slide joints to control")
    if base == "auto":
        base = "floating" if info.floating else "fixed"
    rate = update_rate_for(info.timestep)
    names = [j.name for j in joints]
    kp = [j.stiffness for j in joints]
    kd = [j.damping for j in joints]
    ref = [j.reference for j in joints]
    try:  # relative to the robot file, so that the two can move together
        model_ref = os.path.relpath(model_path.resolve(), out.resolve().parent)
    except ValueError:  # another drive (Windows): only an absolute path works
        model_ref = str(model_path.resolve())
    chart = out.with_name(f"{out.stem}_statechart.yaml")
    lines = [
        f"# {name}: generated by `bar init --from-mjcf {model_path.name}`.",
        "# Review limits and gains before a real robot moves. Gains come from the model's",
        f"# position actuators ({sum(j.gains_from == 'actuator' for j in joints)} joints) or "
        f"each joint's inertia ({sum(j.gains_from == 'inertia' for j in joints)});",
        "# Velocity limits: each joint's comment says where from (--motor, the URDF, the motor",
        f"# preset its effort matches, else {_round(default_velocity):g} rad/s); docs/hardware.md, "
        "docs/sim.md.",
        "robot:",
        f"  name: {name}",
        "  # The MIT-mode command range of bar's motor presets (kp 0-500), or the model's",
        "  # own servo gains where higher; set your motors' real ranges here.",
        # Compared with the gains as written (rounded), not as computed.
        f"  stiffness_limit: {max([STIFFNESS_LIMIT, *map(_round, kp)]):g}",
        f"  damping_limit: {max([DAMPING_LIMIT, *map(_round, kd)]):g}",
        "  joints:",
    ]
    for j in joints:
        lines.append(
            f"    - {{name: {j.name}, position_limits: [{_round(j.lower, 6):g}, "
            f"{_round(j.upper, 6):g}], velocity_limit: {_round(j.velocity):g}, "
            f"effort_limit: {_round(j.effort):g}}}" + (f"  # {j.velocity_note}"
                                                       if j.velocity_note else "")
        )
    lines += [
        "",
        "hardware:",
        "  type: mujoco",
        f"  model: {model_ref}",
        f"  base: {base}",
    ]
    if info.keyframe is not None:
        lines.append(f"  keyframe: {info.keyframe}  # the initial state and the standby pose")
    if info.euler:
        lines.append("  integrator: implicitfast  # the model's Euler integrates the MIT damping "
                     "explicitly")
    if base == "floating":
        lines += [
            "  # A simulated gantry: holds the base at its start until released by a script",
            "  # entry (5.0:release) or on entering one of these states, e.g. [locomotion]",
            "  # once a trained policy keeps the robot up.",
            "  support: {type: weld, release_on_states: []}",
        ]
    lines += [
        "",
        "mode_manager:",
        f"  statechart: {chart.name}",
        "",
        "controller_manager:",
        f"  update_rate: {_round(rate, 6):g}",
        "  controllers:",
        "    joint_state_broadcaster:",
        "      type: bar/JointStateBroadcaster",
        "    zero_torque_controller:",
        "      type: bar/ZeroTorqueController",
        "      params:",
        "        joints: &joints " + "[" + ", ".join(names) + "]",
        "    damping_controller:",
        "      type: bar/DampingController",
        "      fallback_controllers: [zero_torque_controller]",
        "      params:",
        "        joints: *joints",
        f"        damping: {_vector(kd)}",
        "    standby_controller:",
        "      type: bar/StandbyController",
        "      fallback_controllers: [damping_controller]",
        "      params:",
        "        joints: *joints",
        f"        target_stiffness: {_vector(kp)}",
        f"        target_damping: {_vector(kd)}",
        "        segment_durations: [3.0]",
        f"        # {_pose_source(info)}, inside the joint limits.",
        f"        pose_segment_0: {_vector(ref)}",
        "    rl_policy_controller:",
        "      type: bar/RLPolicyController",
        "      fallback_controllers: [damping_controller]",
        "      params:",
        "        joints: *joints",
        f"        default_joint_position: {_vector(ref)}",
        f"        action_scale: {_vector([0.25] * len(joints))}",
        f"        stiffness: {_vector(kp)}",
        f"        damping: {_vector(kd)}",
        "    remote_policy_controller:",
        "      type: bar/RemotePolicyController",
        "      fallback_controllers: [damping_controller]",
        "      params:",
        "        joints: *joints",
        "",
    ]
    return "\n".join(lines), chart


def _pose_source(info: ModelInfo) -> str:
    if info.keyframe is None:
        return "The model's reference pose (qpos0; it has no keyframe)"
    return f"The model's keyframe {info.keyframe!r}"


def write_robot_files(
    model_path: Path, out: Path, name: str | None = None, base: str = "auto",
    force: bool = False, keyframe: str | None = None, info: ModelInfo | None = None,
) -> tuple[Path, Path]:
    """Write the robot file and its statechart; refuse to overwrite unless ``force``."""
    text, chart = robot_yaml(model_path, out, name or model_path.stem, base,
                             keyframe=keyframe, info=info)
    for path in (out, chart):
        if path.exists() and not force:
            raise FileExistsError(f"{path} exists; pass --force to overwrite it")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    shutil.copyfile(SHIPPED_CHART, chart)
    return out, chart


def velocity_sources(joints: Sequence[JointInfo]) -> str:
    """How many joints' velocity limits came from where, for bar init's report."""
    labels = {"motor": "--motor", "urdf": "the URDF", "preset": "a motor preset matched by "
              "effort", "default": "bar's default"}
    counts = {k: sum(j.velocity_from == k for j in joints) for k in labels}
    return ", ".join(f"{n} from {labels[k]}" for k, n in counts.items() if n)


__all__ = [
    "STANDING_KEYFRAMES",
    "JointInfo",
    "ModelInfo",
    "MotorChoice",
    "choose_keyframe",
    "inspect_model",
    "parse_motor_choices",
    "robot_yaml",
    "update_rate_for",
    "velocity_sources",
    "write_robot_files",
]
