"""Read a policy's metadata from the ONNX ``metadata_props`` conventions in use.

Three readers, tried in this order; the first whose key is present wins:

1. **bar** — :data:`~bar.policy.metadata.METADATA_KEY` (``bar.policy.v1``): the whole
   :class:`~bar.policy.metadata.PolicyMetadata` as JSON.
2. **mjlab** — comma-separated values: ``joint_names``, ``default_joint_pos``,
   ``joint_stiffness``, ``joint_damping``, ``action_scale`` (one value or one per joint),
   ``observation_names`` and ``command_names``. mjlab does not export the policy period:
   a ``policy_dt`` (or ``dt``, ``step_dt``) key is used when present, otherwise 0.02 s
   (mjlab's default decimation 4 × 5 ms) is assumed and said so in the notes.
3. **json** — JSON-valued keys: ``dof_names``, ``kp``, ``kd`` (lists, or one number for
   every joint), ``default_dof_pos`` / ``default_joint_pos``, ``action_scale``,
   ``policy_dt`` / ``dt`` and ``observation_names``.

Nothing is trusted: every vector's length is checked against the joint names and every
value must be finite. A problem names the key it was read from and both sides.
:class:`MetadataReading` tells what was found, where, and what was wrong.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from bar.policy.metadata import (
    METADATA_KEY,
    METADATA_KEY_PREFIX,
    ObservationTermSpec,
    PolicyMetadata,
)

MJLAB_DEFAULT_POLICY_DT = 0.02
"""mjlab's velocity and tracking tasks: decimation 4 at a 5 ms physics step."""

MJLAB_OBSERVATION_NAMES: dict[str, str] = {
    "base_ang_vel": "base_angular_velocity",
    "projected_gravity": "projected_gravity",
    "joint_pos": "joint_position",
    "joint_pos_rel": "joint_position",
    "joint_vel": "joint_velocity",
    "joint_vel_rel": "joint_velocity",
    "actions": "last_action",
    "last_action": "last_action",
    "base_lin_vel": "base_linear_velocity",
}
"""mjlab observation names → bar term names. Others keep their name (register a term)."""

MJLAB_COMMAND_TERMS: dict[str, tuple[str, dict[str, Any]]] = {
    "twist": ("velocity_command", {}),
    "base_velocity": ("velocity_command", {}),
    "velocity": ("velocity_command", {}),
    "motion": ("reference_motion", {"include_velocity": True}),
}
"""mjlab command names (the ``command`` observation) → bar term and its params."""

_DT_KEYS = ("policy_dt", "dt", "step_dt", "control_dt")


@dataclass
class MetadataReading:
    """What a reader found in ``metadata_props``."""

    metadata: PolicyMetadata | None
    """The metadata, or None when it could not be built (see ``problems``)."""
    source: str
    """``bar.policy.v1``, ``mjlab``, ``json``, or empty when nothing was recognised."""
    where: dict[str, str] = field(default_factory=dict)
    """Each PolicyMetadata field → the key (or assumption) it came from."""
    notes: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    props: dict[str, str] = field(default_factory=dict)
    """Every metadata_props entry of the file, as stored."""

    @property
    def ok(self) -> bool:
        """Whether usable metadata was found."""
        return self.metadata is not None and not self.problems


def read_onnx_props(path: str | Path) -> dict[str, str]:
    """The ``metadata_props`` of an ONNX file, without the ``onnx`` package or parsing the
    graph (:mod:`bar.policy.onnx_wire`)."""
    from bar.policy.onnx_wire import read_onnx_props as read

    return read(path)


def read_props(props: Mapping[str, str]) -> MetadataReading:
    """Pick the reader for ``props`` and run it."""
    props = dict(props)
    bar_keys = sorted(k for k in props if k.startswith(METADATA_KEY_PREFIX))
    if bar_keys:
        reading = _read_bar(props, bar_keys)
    elif "joint_names" in props:
        reading = _read_mjlab(props)
    elif "dof_names" in props:
        reading = _read_json(props)
    else:
        reading = MetadataReading(None, "", problems=[
            f"no policy metadata found: the file has none of {METADATA_KEY} (bar), "
            "joint_names (mjlab) or dof_names (JSON keys); metadata_props keys: "
            f"{sorted(props) or 'none'}. Add bar's with `bar policy attach`."
        ])
    reading.props = props
    return reading


# --------------------------------------------------------------------------- bar
def _read_bar(props: dict[str, str], keys: list[str]) -> MetadataReading:
    reading = MetadataReading(None, METADATA_KEY)
    if METADATA_KEY not in props:
        reading.source = keys[0]
        reading.problems.append(
            f"{keys[0]} is a schema version this bar does not read (it reads {METADATA_KEY})"
        )
        return reading
    if "joint_names" in props or "dof_names" in props:
        reading.notes.append(f"other exporters' keys are present too; {METADATA_KEY} is used")
    try:
        data = json.loads(props[METADATA_KEY])
    except json.JSONDecodeError as exc:
        reading.problems.append(f"{METADATA_KEY} is not valid JSON: {exc}")
        return reading
    _build(reading, data, METADATA_KEY)
    reading.where = {k: METADATA_KEY for k in PolicyMetadata.model_fields}
    return reading


# ------------------------------------------------------------------------- mjlab
def _csv_floats(props: dict[str, str], key: str, reading: MetadataReading) -> list[float] | None:
    text = props.get(key)
    if text is None:
        return None
    values: list[float] = []
    for i, item in enumerate(text.split(",")):
        try:
            values.append(float(item))
        except ValueError:
            reading.problems.append(f"mjlab key {key}: item {i} ({item.strip()!r}) is not a number")
            return None
    return values


def _csv_names(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


def _read_mjlab(props: dict[str, str]) -> MetadataReading:
    reading = MetadataReading(None, "mjlab")
    names = _csv_names(props["joint_names"])
    n = len(names)
    data: dict[str, Any] = {"joint_names": names}
    reading.where["joint_names"] = "mjlab key joint_names"
    for mj_key, field_name in (("default_joint_pos", "default_joint_position"),
                               ("joint_stiffness", "stiffness"),
                               ("joint_damping", "damping"),
                               ("action_scale", "action_scale")):
        values = _csv_floats(props, mj_key, reading)
        if values is None:
            if mj_key not in props:
                reading.problems.append(f"mjlab key {mj_key} is missing")
            continue
        if mj_key == "action_scale" and len(values) == 1 and n != 1:
            values = values * n
            reading.notes.append(f"action_scale is one value ({values[0]}) for every joint")
        values = _checked_vector(reading, f"mjlab key {mj_key}", values, n)
        if values is not None:
            data[field_name] = values
            reading.where[field_name] = f"mjlab key {mj_key}"
    data["policy_dt"] = _policy_dt(props, reading, "mjlab", MJLAB_DEFAULT_POLICY_DT)
    if "observation_names" in props:
        commands = _csv_names(props.get("command_names", ""))
        data["observations"] = _mjlab_terms(_csv_names(props["observation_names"]), commands,
                                            reading)
        reading.where["observations"] = "mjlab keys observation_names, command_names"
    else:
        reading.problems.append("mjlab key observation_names is missing: the observation "
                                "layout is unknown")
    if not reading.problems:
        _build(reading, data, "mjlab keys")
    return reading


def _mjlab_terms(names: list[str], commands: list[str],
                 reading: MetadataReading) -> list[dict[str, Any]]:
    terms: list[dict[str, Any]] = []
    for name in names:
        if name == "velocity_commands":
            # mjlab's velocity task: generated_commands(command_name="base_velocity").
            terms.append({"name": "velocity_command"})
            continue
        if name in ("command", "commands", "generated_commands"):
            if not commands:
                reading.problems.append("observation 'command' but command_names is empty")
            for command in commands:
                term, params = MJLAB_COMMAND_TERMS.get(command, (command, {}))
                terms.append({"name": term, "params": dict(params)})
                if command not in MJLAB_COMMAND_TERMS:
                    reading.notes.append(f"command {command!r} has no bar term; register one "
                                         f"named {command!r}")
            continue
        bar_name = MJLAB_OBSERVATION_NAMES.get(name, name)
        if name not in MJLAB_OBSERVATION_NAMES:
            reading.notes.append(f"observation {name!r} has no bar equivalent; register a term "
                                 f"named {name!r}")
        terms.append({"name": bar_name})
    return terms


# -------------------------------------------------------------------------- json
def _json_value(props: dict[str, str], key: str, reading: MetadataReading) -> Any:
    try:
        return json.loads(props[key])
    except json.JSONDecodeError as exc:
        reading.problems.append(f"JSON key {key} is not valid JSON: {exc}")
        return None


def _read_json(props: dict[str, str]) -> MetadataReading:
    from bar.policy.holosoma import (
        HOLOSOMA_ACTION_SCALE,
        HOLOSOMA_POLICY_DT,
        loco_preset,
    )

    reading = MetadataReading(None, "json")
    names = _json_value(props, "dof_names", reading)
    if not (isinstance(names, list) and all(isinstance(s, str) for s in names)):
        if not reading.problems:
            reading.problems.append("JSON key dof_names is not a list of joint names")
        return reading
    n = len(names)
    data: dict[str, Any] = {"joint_names": names}
    reading.where["joint_names"] = "JSON key dof_names"
    # holosoma's files carry no layout; holosoma_inference's loco config supplies it.
    # Only loco policies carry command ranges (holosoma's WBT files have command_ranges null).
    loco = props.get("command_ranges", "null").strip() not in ("null", "")
    preset = None if "observation_names" in props or not loco else loco_preset(names)
    if preset is not None:
        robot, values = preset
        reading.source = "holosoma"
        what = f"holosoma_inference loco-{robot.replace('_', '-')} config"
        data.update(default_joint_position=list(values["default_joint_position"]),
                    action_scale=[HOLOSOMA_ACTION_SCALE] * n, policy_dt=HOLOSOMA_POLICY_DT,
                    observations=[dict(t) for t in values["observations"]])
        for key in ("default_joint_position", "action_scale", "policy_dt", "observations"):
            reading.where[key] = what
        reading.notes.append(f"dof_names are holosoma's {robot}: observation layout, default "
                             f"pose, action scale and policy_dt from {what}")
    for keys, field_name in ((("kp", "stiffness"), "stiffness"),
                             (("kd", "damping"), "damping"),
                             (("default_dof_pos", "default_joint_pos",
                               "default_joint_position"), "default_joint_position"),
                             (("action_scale",), "action_scale")):
        found = next((k for k in keys if k in props), None)
        if found is None:
            if field_name not in data:
                reading.problems.append(f"JSON key {keys[0]} is missing")
            continue
        key = found
        value = _json_value(props, key, reading)
        if value is None:
            continue
        vector = _as_vector(reading, f"JSON key {key}", value, names)
        vector = _checked_vector(reading, f"JSON key {key}", vector, n) if vector else None
        if vector is not None:
            data[field_name] = vector
            reading.where[field_name] = f"JSON key {key}"
    if "command_ranges" in props:
        ranges = _command_ranges(_json_value(props, "command_ranges", reading), reading)
        if ranges:
            data["command_ranges"] = ranges
            reading.where["command_ranges"] = "JSON key command_ranges"
    if preset is None or any(k in props for k in _DT_KEYS):
        data["policy_dt"] = _policy_dt(props, reading, "JSON", None)
    if "observation_names" in props:
        obs = _json_value(props, "observation_names", reading)
        if isinstance(obs, list) and all(isinstance(s, str) for s in obs):
            data["observations"] = _mjlab_terms(obs, [], reading)
            reading.where["observations"] = "JSON key observation_names"
        else:
            reading.problems.append("JSON key observation_names is not a list of names")
    elif preset is None:
        reading.problems.append("JSON key observation_names is missing and dof_names match no "
                                "holosoma loco robot with command ranges: the observation "
                                "layout is unknown (attach bar's metadata)")
    if not reading.problems:
        _build(reading, data, "JSON keys")
    return reading


def _command_ranges(value: Any, reading: MetadataReading) -> dict[str, list[float]]:
    """holosoma's/IsaacLab's range mapping → bar's keys; heading and nulls are dropped."""
    from bar.policy.holosoma import HOLOSOMA_RANGE_KEYS

    if value is None:
        return {}
    if not isinstance(value, dict):
        reading.problems.append("command_ranges is not a mapping of ranges")
        return {}
    out: dict[str, list[float]] = {}
    for key, rng in value.items():
        bar_key = HOLOSOMA_RANGE_KEYS.get(key)
        if bar_key is None or rng is None:
            continue
        if not (isinstance(rng, list | tuple) and len(rng) == 2
                and all(isinstance(v, int | float) and math.isfinite(v) for v in rng)):
            reading.problems.append(f"command_ranges.{key} is {rng!r}; it must be [low, high]")
            continue
        out[bar_key] = [float(rng[0]), float(rng[1])]
    return out


def _as_vector(reading: MetadataReading, what: str, value: Any,
               names: list[str]) -> list[float] | None:
    if isinstance(value, bool):
        reading.problems.append(f"{what} is a boolean, not numbers")
        return None
    if isinstance(value, int | float):
        return [float(value)] * len(names)
    if isinstance(value, dict):
        missing = [j for j in names if j not in value]
        if missing:
            reading.problems.append(f"{what} has no value for {missing}")
            return None
        value = [value[j] for j in names]
    if not isinstance(value, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        reading.problems.append(f"{what} is not a list of numbers")
        return None
    return [float(v) for v in value]


# ------------------------------------------------------------------------ shared
def _checked_vector(reading: MetadataReading, what: str, values: list[float],
                    n: int) -> list[float] | None:
    if len(values) != n:
        reading.problems.append(f"{what} has {len(values)} values; joint_names has {n}")
        return None
    bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
    if bad:
        reading.problems.append(f"{what} holds non-finite values at {bad}")
        return None
    return values


def _policy_dt(props: dict[str, str], reading: MetadataReading, kind: str,
               default: float | None) -> float | None:
    for key in _DT_KEYS:
        if key in props:
            try:
                value = float(json.loads(props[key]))
            except (ValueError, TypeError):
                reading.problems.append(f"{kind} key {key} ({props[key]!r}) is not a number")
                return None
            if not (math.isfinite(value) and value > 0):
                reading.problems.append(f"{kind} key {key} is {value}; it must be > 0")
                return None
            reading.where["policy_dt"] = f"{kind} key {key}"
            return value
    if default is None:
        reading.problems.append(f"no policy_dt key ({', '.join(_DT_KEYS)}): the policy period "
                                "is unknown (attach bar's metadata)")
        return None
    reading.where["policy_dt"] = f"assumed (no {kind} key)"
    reading.notes.append(f"policy_dt is not in the file; assumed {default} s (mjlab's default "
                         "decimation); attach bar's metadata to state it")
    return default


def _build(reading: MetadataReading, data: Any, what: str) -> None:
    try:
        reading.metadata = PolicyMetadata.model_validate(data)
    except ValidationError as exc:
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"])
            message = str(err["msg"]).removeprefix("Value error, ")
            reading.problems.append(f"{what}: {loc + ': ' if loc else ''}{message}")


def observation_names(metadata: PolicyMetadata) -> list[str]:
    """The observation term names, in packing order."""
    return [t.name for t in metadata.observations]


__all__ = [
    "MetadataReading",
    "ObservationTermSpec",
    "observation_names",
    "read_onnx_props",
    "read_props",
]
