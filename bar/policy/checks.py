"""A policy's metadata against the robot and the controller that runs it.

Every check returns problems in words that name both sides ("stiffness for left_knee is
120 in rl_policy_controller.params; walk.onnx (mjlab key joint_stiffness) says 100"). The
same functions serve ``bar validate``, ``bar policy inspect --config``, the controller's
``on_configure`` and the runner's start.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bar.control.limits import JointLimits
from bar.policy.engine import load_metadata
from bar.policy.errors import PolicyError
from bar.policy.inputs import PolicyInputsSpec, build_providers
from bar.policy.metadata import PolicyMetadata
from bar.policy.observation import ObservationPacker
from bar.policy.onnx_model import graph_signature, signature_problems
from bar.policy.readers import MetadataReading
from bar.policy.terms import TermContext
from bar.suggest import did_you_mean

TICK_TOLERANCE = 1e-6
GRID_EPSILON = 1e-6
"""Slack in :func:`policy_step`: ``0.3 / 0.1`` is 2.9999999999999996 in floating point."""
VALUE_TOLERANCE = 1e-3
"""mjlab writes 3 decimals: values agree when within 1e-3 (absolute or relative)."""


def policy_ticks(policy_dt: float, update_rate: float) -> int | None:
    """Control ticks per inference, or None when ``policy_dt`` is not a whole number of them."""
    ticks = policy_dt * update_rate
    whole = round(ticks)
    if whole < 1 or abs(ticks - whole) > TICK_TOLERANCE * max(1.0, ticks):
        return None
    return int(whole)


def policy_step(t: float, policy_dt: float) -> int:
    """The index of the policy step control time ``t`` falls in: ``floor(t / policy_dt + ε)``.

    A runner steps on the first joint state whose index differs from the last one it acted
    on, and ``bar sim``'s lockstep waits at exactly those ticks; both call this, so they
    agree on every tick (a stamp a hair below a multiple of ``policy_dt`` counts as on it).
    """
    return math.floor(t / policy_dt + GRID_EPSILON)


def tick_problem(policy_dt: float, update_rate: float) -> str:
    """Why ``policy_dt`` does not fit the control rate (empty when it does)."""
    if policy_ticks(policy_dt, update_rate) is not None:
        return ""
    return (f"policy_dt {policy_dt} s is {policy_dt * update_rate:.6g} control ticks at "
            f"{update_rate:g} Hz; it must be a whole number of ticks (e.g. "
            f"{max(1, round(policy_dt * update_rate)) / update_rate:g} s)")


def robot_problems(metadata: PolicyMetadata, limits: Sequence[JointLimits], source: str,
                   where: Mapping[str, str] | None = None) -> list[str]:
    """Joint names exist in the robot; defaults inside limits; gains inside gain limits."""
    where = where or {}
    by_name = {lim.name: lim for lim in limits}
    names = list(by_name)
    out: list[str] = []
    for joint in metadata.joint_names:
        if joint not in by_name:
            hint = did_you_mean(joint, names)
            out.append(f"{source} ({where.get('joint_names', 'joint_names')}) names joint "
                       f"{joint!r}, which is not a joint of the robot{hint}")
    for i, joint in enumerate(metadata.joint_names):
        lim = by_name.get(joint)
        if lim is None:
            continue
        q = metadata.default_joint_position[i]
        if not lim.position_min <= q <= lim.position_max:
            out.append(f"{source} default_joint_position for {joint} is {q} rad, outside the "
                       f"robot's limits [{lim.position_min}, {lim.position_max}]")
        for key, top in (("stiffness", lim.stiffness_max), ("damping", lim.damping_max)):
            value = getattr(metadata, key)[i]
            if value > top:
                out.append(f"{source} {key} for {joint} is {value}; the robot's {key} limit "
                           f"is {top}")
    return out


def params_problems(
    metadata: PolicyMetadata,
    joints: Sequence[str],
    vectors: Mapping[str, Sequence[float]],
    owner: str,
    source: str,
    where: Mapping[str, str] | None = None,
) -> list[tuple[str, str]]:
    """(param, message) for each per-joint value where ``owner``'s params and the file differ.

    ``vectors`` maps PolicyMetadata field names (default_joint_position, action_scale,
    stiffness, damping) to the controller's values in ``joints`` order.
    """
    where = where or {}
    out: list[tuple[str, str]] = []
    policy_set = set(metadata.joint_names)
    if set(joints) != policy_set:
        missing = [j for j in joints if j not in policy_set]
        extra = [j for j in metadata.joint_names if j not in set(joints)]
        parts = []
        if missing:
            parts.append(f"{owner} joints {missing} are not driven by {source}")
        if extra:
            parts.append(f"{source} drives {extra}, which {owner} does not claim")
        out.append(("joints", "; ".join(parts) or f"{owner} and {source} name different joints"))
        return out
    index = {j: i for i, j in enumerate(metadata.joint_names)}
    for key, values in vectors.items():
        file_values = getattr(metadata, key)
        if len(values) != len(joints):
            continue  # the params' own check reports it
        for joint, value in zip(joints, values, strict=True):
            theirs = file_values[index[joint]]
            if not math.isclose(value, theirs, rel_tol=VALUE_TOLERANCE, abs_tol=VALUE_TOLERANCE):
                out.append((key, f"{key} for {joint} is {value} in {owner}.params; {source} "
                                 f"({where.get(key, key)}) says {theirs}"))
    return out


@dataclass
class PreparedPolicy:
    """A policy file read and its observation layout built (no session)."""

    path: Path
    reading: MetadataReading
    metadata: PolicyMetadata
    observation_dim: int
    labels: list[tuple[str, int, int]]
    """(term, size, history) in packing order."""


def prepare(path: Path, inputs: PolicyInputsSpec, base_dir: Path) -> PreparedPolicy:
    """Read ``path``'s metadata, load its inputs and pack its layout; check the graph's sizes.

    Raises :class:`PolicyError` with every reason it is unusable.
    """
    reading = load_metadata(path)
    metadata = reading.metadata
    assert metadata is not None
    names = tuple(metadata.joint_names)
    providers = build_providers(inputs, base_dir, names, metadata.policy_dt)
    context = TermContext(names, np.asarray(metadata.default_joint_position), metadata.policy_dt,
                          providers)
    packer = ObservationPacker(metadata.observations, context)
    try:
        ins, outs = graph_signature(path)
    except Exception as exc:
        raise PolicyError(f"{path} is not a readable ONNX file: {exc}") from None
    problems = signature_problems(ins, outs, packer.dim, metadata.action_dim)
    if problems:
        raise PolicyError(f"{path.name}: " + "; ".join(problems))
    return PreparedPolicy(path, reading, metadata, packer.dim, packer.labels)


def describe_source(prepared: PreparedPolicy) -> str:
    """``walk.onnx`` — how problems name the file."""
    return prepared.path.name
