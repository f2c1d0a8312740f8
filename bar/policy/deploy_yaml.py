"""unitree_rl_mjlab's ``deploy.yaml``: the deploy config written beside a policy.

Layout (``deploy/robots/<robot>/config/policy/<task>/<version>/params/deploy.yaml`` in
unitreerobotics/unitree_rl_mjlab, rendered by ``scripts/export_deploy.py``)::

    joint_ids_map: [0, 1, ...]      # policy joint i is the SDK's joint joint_ids_map[i]
    step_dt: 0.02
    stiffness: [...]                # policy order, as the next two
    damping: [...]
    default_joint_pos: [...]
    commands: {base_velocity: {ranges: {lin_vel_x: [lo, hi], lin_vel_y: .., ang_vel_z: ..}}}
    actions:
      JointPositionAction: {clip: null, joint_names: [.*], scale: [...], offset: [...]}
    observations:                   # packing order = file order
      base_ang_vel: {params: {}, clip: null, scale: [1, 1, 1], history_length: 1}
      ...

The file names no joints: they come from the robot file, whose joint order is the SDK
order these indices count in.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bar.policy.readers import MetadataReading, _build, _checked_vector

SOURCE = "unitree deploy.yaml"
UNITREE_STAND_BELOW = 0.1
"""unitree_rl_mjlab's ``phase`` observation is zero while |v_xy| + |ω_z| <= 0.1."""

OBSERVATION_TERMS: dict[str, str] = {
    "base_ang_vel": "base_angular_velocity",
    "base_lin_vel": "base_linear_velocity",
    "projected_gravity": "projected_gravity",
    "velocity_commands": "velocity_command",
    "gait_phase": "gait_phase",
    "joint_pos_rel": "joint_position",
    "joint_pos": "joint_position",
    "joint_vel_rel": "joint_velocity",
    "joint_vel": "joint_velocity",
    "last_action": "last_action",
}
"""deploy.yaml observation names → bar terms; others keep their name (register a term)."""


def deploy_yaml_beside(onnx_path: Path) -> Path | None:
    """``deploy.yaml`` next to the policy, or in ``../params/`` (unitree's exported/ layout)."""
    for candidate in (onnx_path.parent / "deploy.yaml",
                      onnx_path.parent.parent / "params" / "deploy.yaml"):
        if candidate.is_file():
            return candidate
    return None


def read_deploy_yaml(path: Path, robot_joints: Sequence[str]) -> MetadataReading:
    """Read ``path`` against the robot's joints (SDK order); problems name the key."""
    from bar.errors import ConfigError
    from bar.files.yaml_source import load_yaml

    reading = MetadataReading(None, SOURCE)
    try:
        doc, _ = load_yaml(path)
    except ConfigError as exc:
        reading.problems.append(f"{path}: not readable YAML: {exc}")
        return reading
    if not isinstance(doc, dict):
        reading.problems.append(f"{path}: expected a mapping at the top")
        return reading
    where = f"{path.name}"
    names = _joint_names(doc, robot_joints, reading, where)
    if names is None:
        return reading
    n = len(names)
    data: dict[str, Any] = {"joint_names": names}
    reading.where["joint_names"] = f"{where} joint_ids_map + the robot's joint order"
    for key, field_name in (("stiffness", "stiffness"), ("damping", "damping"),
                            ("default_joint_pos", "default_joint_position")):
        vector = _vector(doc.get(key), f"{where} {key}", n, reading)
        if vector is not None:
            data[field_name] = vector
            reading.where[field_name] = f"{where} {key}"
    step_dt = doc.get("step_dt")
    if isinstance(step_dt, int | float) and not isinstance(step_dt, bool) and step_dt > 0:
        data["policy_dt"] = float(step_dt)
        reading.where["policy_dt"] = f"{where} step_dt"
    else:
        reading.problems.append(f"{where} step_dt is {step_dt!r}; it must be a number > 0")
    _action(doc, names, data, reading, where)
    data["observations"] = _observations(doc.get("observations"), reading, where)
    reading.where["observations"] = f"{where} observations (file order)"
    ranges = ((doc.get("commands") or {}).get("base_velocity") or {}).get("ranges")
    if isinstance(ranges, dict):
        data["command_ranges"] = {k: v for k, v in ranges.items()
                                  if k in ("lin_vel_x", "lin_vel_y", "ang_vel_z")
                                  and v is not None}
        reading.where["command_ranges"] = f"{where} commands.base_velocity.ranges"
    if not reading.problems:
        _build(reading, data, where)
    return reading


def _joint_names(doc: dict[str, Any], robot_joints: Sequence[str], reading: MetadataReading,
                 where: str) -> list[str] | None:
    ids = doc.get("joint_ids_map")
    if not (isinstance(ids, list) and ids and all(isinstance(i, int) for i in ids)):
        reading.problems.append(f"{where} joint_ids_map is {ids!r}; it must be a list of "
                                "joint indices")
        return None
    bad = [i for i in ids if not 0 <= i < len(robot_joints)]
    if bad:
        reading.problems.append(f"{where} joint_ids_map holds {bad}; the robot has "
                                f"{len(robot_joints)} joints (0..{len(robot_joints) - 1})")
        return None
    if len(set(ids)) != len(ids):
        reading.problems.append(f"{where} joint_ids_map lists a joint twice: {ids}")
        return None
    return [robot_joints[i] for i in ids]


def _vector(value: Any, what: str, n: int, reading: MetadataReading) -> list[float] | None:
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value] * n
    if not (isinstance(value, list)
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        reading.problems.append(f"{what} is {value!r}; it must be numbers")
        return None
    return _checked_vector(reading, what, [float(v) for v in value], n)


def _action(doc: dict[str, Any], names: list[str], data: dict[str, Any],
            reading: MetadataReading, where: str) -> None:
    action = (doc.get("actions") or {}).get("JointPositionAction")
    if not isinstance(action, dict):
        reading.problems.append(f"{where} has no actions.JointPositionAction")
        return
    key = f"{where} actions.JointPositionAction"
    patterns = action.get("joint_names") or [".*"]
    unmatched = [j for j in names if not any(re.fullmatch(str(p), j) for p in patterns)]
    if unmatched:
        reading.problems.append(f"{key}.joint_names {patterns} leave {unmatched} undriven; bar "
                                "maps one action per policy joint")
    if action.get("clip") is not None:
        clip = _action_clip(action["clip"], f"{key}.clip", names, reading)
        if clip is not None:
            data["action_clip"] = clip
            reading.where["action_clip"] = f"{key}.clip"
    scale = _vector(action.get("scale", 1.0), f"{key}.scale", len(names), reading)
    if scale is not None:
        data["action_scale"] = scale
        reading.where["action_scale"] = f"{key}.scale"
    if action.get("offset") is not None:
        offset = _vector(action["offset"], f"{key}.offset", len(names), reading)
        if offset is not None:
            data["action_offset"] = offset
            reading.where["action_offset"] = f"{key}.offset"


def _observations(obs: Any, reading: MetadataReading, where: str) -> list[dict[str, Any]]:
    if not isinstance(obs, dict) or not obs:
        reading.problems.append(f"{where} observations is missing or empty")
        return []
    terms: list[dict[str, Any]] = []
    for name, spec in obs.items():
        spec = spec or {}
        key = f"{where} observations.{name}"
        bar_name = OBSERVATION_TERMS.get(name, name)
        if name not in OBSERVATION_TERMS:
            reading.notes.append(f"observation {name!r} has no bar equivalent; register a term "
                                 f"named {name!r}")
        term: dict[str, Any] = {"name": bar_name}
        params = dict(spec.get("params") or {})
        if name == "gait_phase":
            period = params.get("period")
            if not (isinstance(period, int | float) and period > 0):
                reading.problems.append(f"{key}.params.period is {period!r}; it must be > 0")
            term["params"] = {"period_s": period, "stand_below": UNITREE_STAND_BELOW}
        elif name == "velocity_commands":
            if params.get("command_name", "base_velocity") != "base_velocity":
                reading.problems.append(f"{key}.params.command_name "
                                        f"{params['command_name']!r}: bar feeds base_velocity")
        elif params and bar_name == name:
            term["params"] = params
        scale = spec.get("scale")
        if isinstance(scale, list) and scale:
            term["scale"] = float(scale[0]) if all(v == scale[0] for v in scale) \
                else [float(v) for v in scale]
        elif isinstance(scale, int | float) and not isinstance(scale, bool):
            term["scale"] = float(scale)
        clip = spec.get("clip")
        if clip is not None:
            if isinstance(clip, list) and len(clip) == 2 and all(
                    isinstance(v, int | float) and math.isfinite(v) for v in clip):
                term["clip"] = (float(clip[0]), float(clip[1]))
            else:
                reading.problems.append(f"{key}.clip is {clip!r}; it must be null or [low, high]")
        history = spec.get("history_length", 1)
        if isinstance(history, int) and history >= 1:
            term["history"] = history
        elif history not in (0, None):
            reading.problems.append(f"{key}.history_length is {history!r}; it must be >= 1")
        terms.append(term)
    return terms


def _bounds(value: Any) -> tuple[float, float] | None:
    """``[low, high]`` as finite floats with low < high, else None."""
    if (isinstance(value, list | tuple) and len(value) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                    for v in value) and value[0] < value[1]):
        return float(value[0]), float(value[1])
    return None


def _action_clip(value: Any, what: str, names: Sequence[str],
                 reading: MetadataReading) -> list[tuple[float, float] | None] | None:
    """The action's ``clip`` per joint: ``[low, high]`` for every joint, one per joint, or
    IsaacLab's ``{joint pattern: [low, high]}`` (joints no pattern matches: not clipped)."""
    if isinstance(value, dict):
        out: list[tuple[float, float] | None] = [None] * len(names)
        for pattern, raw in value.items():
            bounds = _bounds(raw)
            if bounds is None:
                reading.problems.append(f"{what}[{pattern!r}] is {raw!r}; expected [low, high] "
                                        "with low < high")
                return None
            for i, joint in enumerate(names):
                if out[i] is None and re.fullmatch(str(pattern), joint):
                    out[i] = bounds
        return out
    if (single := _bounds(value)) is not None:
        return [single] * len(names)
    if isinstance(value, list) and len(value) == len(names):
        per_joint = [_bounds(v) for v in value]
        if all(b is not None for b in per_joint):
            return per_joint
    reading.problems.append(f"{what} is {value!r}; expected null, [low, high], one [low, high] "
                            f"per joint ({len(names)}), or {{joint pattern: [low, high]}}")
    return None
