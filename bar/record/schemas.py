"""JSON schemas and encoders for recording bar's messages in MCAP, readable by Foxglove.

Times are ``{"sec", "nsec"}`` objects, as Foxglove expects of JSON-encoded messages: stack
seconds, plus ``epoch_ns`` when a recording or the live view puts them on the real epoch.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from bar.msgs import ControlMode, Imu, JointState, MITCommand, SafetyStatus, StandbyState

TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}
HEADER = {
    "type": "object",
    "properties": {"stamp": TIME, "frame_id": {"type": "string"}},
}
NUMBERS = {"type": "array", "items": {"type": "number"}}
STRINGS = {"type": "array", "items": {"type": "string"}}


def _schema(title: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {"$schema": "http://json-schema.org/draft-07/schema#", "title": title,
            "type": "object", "properties": {"header": HEADER, **properties}}


SCHEMAS: dict[str, dict[str, Any]] = {
    "bar_msgs/JointState": _schema("bar_msgs/JointState", {
        "name": STRINGS, "position": NUMBERS, "velocity": NUMBERS, "effort": NUMBERS}),
    "bar_msgs/MITCommand": _schema("bar_msgs/MITCommand", {
        "joint_names": STRINGS, "position": NUMBERS, "velocity": NUMBERS, "effort": NUMBERS,
        "stiffness": NUMBERS, "damping": NUMBERS}),
    "bar_msgs/Imu": _schema("bar_msgs/Imu", {
        "orientation": {"type": "object", "properties": {
            k: {"type": "number"} for k in ("x", "y", "z", "w")}},
        "angular_velocity": {"type": "object", "properties": {
            k: {"type": "number"} for k in ("x", "y", "z")}},
        "linear_acceleration": {"type": "object", "properties": {
            k: {"type": "number"} for k in ("x", "y", "z")}}}),
    "bar_msgs/ControlMode": _schema("bar_msgs/ControlMode", {
        "state": {"type": "string"}, "active_controller": {"type": "string"},
        "time_in_state": {"type": "number"}, "last_refused_intent": {"type": "string"},
        "last_refusal_reason": {"type": "string"}}),
    "bar_msgs/SafetyStatus": _schema("bar_msgs/SafetyStatus", {
        "ok": {"type": "boolean"}, "message": {"type": "string"},
        "faults": {"type": "array", "items": {"type": "object", "properties": {
            "kind": {"type": "string"}, "joint": {"type": "string"},
            "value": {"type": ["number", "null"]}, "limit": {"type": ["number", "null"]}}}}}),
    "bar_msgs/StandbyState": _schema("bar_msgs/StandbyState", {
        "is_finished": {"type": "boolean"}, "segment": {"type": "integer"},
        "progress": {"type": "number"}}),
}

SCHEMA_OF: dict[type, str] = {
    JointState: "bar_msgs/JointState",
    MITCommand: "bar_msgs/MITCommand",
    Imu: "bar_msgs/Imu",
    ControlMode: "bar_msgs/ControlMode",
    SafetyStatus: "bar_msgs/SafetyStatus",
    StandbyState: "bar_msgs/StandbyState",
}


def stamp(t: float, epoch_ns: int = 0) -> dict[str, int]:
    """Seconds (plus ``epoch_ns`` nanoseconds) → ``{"sec", "nsec"}``."""
    ns = max(0, epoch_ns + round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _list(values: Any) -> list[float | None]:
    array = np.asarray(values, dtype=float)
    if array.ndim != 1:  # not a vector: what float() makes of each element, or its error
        return [_num(float(v)) for v in values]
    out: list[float | None] = array.tolist()  # one call, not one float() per number
    if not np.isfinite(array).all():
        out = [_num(v) for v in array.tolist()]
    return out


def to_json(msg: Any, epoch_ns: int = 0) -> dict[str, Any]:
    """The JSON form of a bar message (non-finite numbers become null)."""
    out: dict[str, Any] = {"header": {"stamp": stamp(msg.header.stamp, epoch_ns),
                                      "frame_id": msg.header.frame_id}}
    if isinstance(msg, JointState):
        out.update(name=list(msg.name), position=_list(msg.position),
                   velocity=_list(msg.velocity), effort=_list(msg.effort))
    elif isinstance(msg, MITCommand):
        out.update(joint_names=list(msg.joint_names), position=_list(msg.position),
                   velocity=_list(msg.velocity), effort=_list(msg.effort),
                   stiffness=_list(msg.stiffness), damping=_list(msg.damping))
    elif isinstance(msg, Imu):
        w, x, y, z = _list(msg.orientation)
        out["orientation"] = {"x": x, "y": y, "z": z, "w": w}
        out["angular_velocity"] = dict(zip("xyz", _list(msg.angular_velocity), strict=True))
        out["linear_acceleration"] = dict(
            zip("xyz", _list(msg.linear_acceleration), strict=True))
    elif isinstance(msg, ControlMode):
        out.update(state=msg.state, active_controller=msg.active_controller,
                   time_in_state=_num(msg.time_in_state),
                   last_refused_intent=msg.last_refused_intent,
                   last_refusal_reason=msg.last_refusal_reason)
    elif isinstance(msg, SafetyStatus):
        out.update(ok=msg.ok, message=msg.message, faults=[
            {"kind": str(f.kind), "joint": f.joint, "value": _num(f.value),
             "limit": _num(f.limit)} for f in msg.faults])
    elif isinstance(msg, StandbyState):
        out.update(is_finished=msg.is_finished, segment=msg.segment,
                   progress=_num(msg.progress))
    else:
        raise TypeError(f"no JSON form for {type(msg).__name__}")
    return out


def encode(msg: Any, epoch_ns: int = 0) -> bytes:
    """JSON bytes of a message."""
    return dumps(to_json(msg, epoch_ns))


def dumps(message: dict[str, Any]) -> bytes:
    """JSON bytes of a message's JSON form."""
    return json.dumps(message, separators=(",", ":")).encode()
