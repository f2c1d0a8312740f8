"""``bar init --from-mjcf MODEL.xml --policy FILE.onnx``: a robot file that runs that policy.

:func:`apply_policy` takes the robot file ``bar init`` generated for the model and makes
the policy drive it, in both tiers:

* ``rl_policy_controller`` (the chart's *locomotion* state, START_LOCOMOTION) runs the file
  in-process: ``policy``, ``observation_dim``/``action_dim``, and the policy's default joint
  position, action scale and gains, in the robot's joint order;
* ``policy_runner`` names the same file, so ``bar policy run ROBOT.yaml`` (the *remote*
  state, START_REMOTE) runs it out of process;
* standby goes to the policy's default joint position with the policy's gains, so the
  switch into either policy state starts where the policy expects;
* the simulated support lets go on entering ``locomotion`` or ``remote``;
* the robot's ``stiffness_limit``/``damping_limit`` admit the policy's gains.

Metadata comes from the ONNX file (any format ``bar policy inspect`` reads) or from
``--policy-metadata META`` (bar's YAML, unitree's ``deploy.yaml``, holosoma/mjlab keys —
what ``bar policy attach`` takes); then the file is converted once, with bar's metadata,
next to the robot file, so nothing later needs the robot's joint order to read it.

The policy must cover exactly the robot's joints and its ``policy_dt`` must be a whole
number of control ticks; otherwise the reason is raised as a ValueError naming both sides.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedSeq

from bar.errors import BarError
from bar.policy.metadata import PolicyMetadata

POLICY_STATES = ("locomotion", "remote")
"""Chart states that run the policy: the support is released on entering them."""


@dataclass
class PolicyPlan:
    """What :func:`apply_policy` did, for ``bar init`` to print."""

    policy_ref: str
    """The policy file as the robot file names it (relative to the robot file)."""
    kind: str
    """The metadata's format (``holosoma``, ``mjlab``, ``unitree deploy.yaml``, ``bar``...)."""
    converted: Path | None
    """The ONNX file written with bar's metadata, if one was."""
    observation_dim: int
    notes: list[str] = field(default_factory=list)


def _yaml() -> YAML:
    y = YAML()
    y.preserve_quotes = True
    y.width = 4096  # vectors stay on one line
    return y


def _flow(values: list[float]) -> CommentedSeq:
    seq = CommentedSeq(float(f"{v:.6g}") for v in values)
    seq.fa.set_flow_style()
    return seq


def _relative(path: Path, robot: Path) -> str:
    try:
        return os.path.relpath(path.resolve(), robot.resolve().parent)
    except ValueError:  # another drive (Windows)
        return str(path.resolve())


def read_policy(policy: Path, joints: list[str], metadata: Path | None) -> tuple[
        PolicyMetadata, str, list[str], bool]:
    """The policy's metadata, its format, the reader's notes, and whether to convert.

    Conversion is needed when the metadata is not in the file (``metadata`` given, or a
    ``deploy.yaml`` beside it that indexes the robot's joints).
    """
    from bar.config.policy_metadata import metadata_from_file
    from bar.policy.deploy_yaml import SOURCE as DEPLOY_SOURCE
    from bar.policy.policy_file import read_metadata

    if not policy.is_file():
        raise BarError(f"--policy {policy} does not exist")
    if metadata is not None:
        converted = metadata_from_file(metadata, policy, joints)
        return converted.metadata, converted.kind, converted.notes, True
    try:
        reading = read_metadata(policy, joints)
    except Exception as exc:  # onnx's DecodeError and friends
        raise BarError(f"--policy {policy} is not a readable ONNX file: {exc}") from None
    if not reading.ok or reading.metadata is None:
        why = "; ".join(reading.problems) or "it carries no metadata bar can read"
        raise BarError(f"--policy {policy.name}: {why} (give the metadata with "
                       "--policy-metadata META)")
    beside = reading.source == DEPLOY_SOURCE  # indexes the robot's joints: convert once
    return reading.metadata, reading.source, list(reading.notes), beside


def _check_fit(meta: PolicyMetadata, joints: list[str], update_rate: float,
               policy: str) -> None:
    from bar.policy.checks import tick_problem

    missing = [j for j in meta.joint_names if j not in joints]
    extra = [j for j in joints if j not in meta.joint_names]
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"{len(missing)} of its joints are not the model's ({missing[:4]}"
                         f"{'...' if len(missing) > 4 else ''})")
        if extra:
            parts.append(f"the model has {len(extra)} joints it does not drive ({extra[:4]}"
                         f"{'...' if len(extra) > 4 else ''})")
        raise ValueError(f"--policy {policy} does not fit the model: " + "; ".join(parts)
                         + "; a policy must drive exactly the model's joints")
    if problem := tick_problem(meta.policy_dt, update_rate):
        raise ValueError(f"--policy {policy}: {problem}")


def apply_policy(text: str, robot: Path, policy: Path, metadata: Path | None = None) -> tuple[
        str, PolicyPlan]:
    """The robot file ``text`` (as bar init wrote it for ``robot``) running ``policy``."""
    from bar.policy.onnx_model import attach_metadata
    from bar.policy.terms import static_size

    y = _yaml()
    data: Any = y.load(text)
    joints = [str(j["name"]) for j in data["robot"]["joints"]]
    meta, kind, notes, convert = read_policy(policy, joints, metadata)
    controllers = data["controller_manager"]["controllers"]
    _check_fit(meta, joints, float(data["controller_manager"]["update_rate"]), policy.name)
    n = len(meta.joint_names)
    sizes = [t.size or static_size(t, n) for t in meta.observations]
    if any(s is None for s in sizes):
        unknown = [t.name for t, s in zip(meta.observations, sizes, strict=True) if s is None]
        raise BarError(f"--policy {policy.name}: the size of {unknown} is not known until a "
                       "robot runs it; give those terms a size in the metadata")
    obs_dim = sum(int(s or 0) * t.history for s, t in zip(sizes, meta.observations, strict=True))

    target = policy
    converted: Path | None = None
    if convert:
        converted = robot.with_name(f"{robot.stem}_{policy.stem}.onnx")
        attach_metadata(policy, meta, converted)
        target = converted
    ref = _relative(target, robot)

    order = [meta.joint_names.index(j) for j in joints]

    def robot_order(values: list[float]) -> CommentedSeq:
        return _flow([values[i] for i in order])

    default = meta.default_joint_position
    kp, kd = meta.stiffness, meta.damping
    rl = controllers["rl_policy_controller"]["params"]
    rl["policy"] = ref
    rl["observation_dim"] = obs_dim
    rl["action_dim"] = n
    rl["default_joint_position"] = robot_order(default)
    rl["action_scale"] = robot_order(meta.action_scale)
    rl["stiffness"] = robot_order(kp)
    rl["damping"] = robot_order(kd)
    standby = controllers["standby_controller"]["params"]
    standby["target_stiffness"] = robot_order(kp)
    standby["target_damping"] = robot_order(kd)
    standby["pose_segment_0"] = robot_order(default)
    limits = data["robot"]
    limits["stiffness_limit"] = max(float(limits["stiffness_limit"]),
                                    float(f"{max(kp) * 1.5 + 1.0:.4g}"))
    limits["damping_limit"] = max(float(limits["damping_limit"]),
                                  float(f"{max(kd) * 1.5 + 1.0:.4g}"))
    support = data.get("hardware", {}).get("support")
    if support is not None:
        support["release_on_states"] = _flow_names(POLICY_STATES)
    data["policy_runner"] = {"policy": ref, "controller": "remote_policy_controller"}
    data.yaml_set_comment_before_after_key(
        "policy_runner", before=f"\nThe same policy out of process: `bar policy run "
                                f"{robot.name}` (the remote state, START_REMOTE).")
    out = io.StringIO()
    y.dump(data, out)
    text = _pose_comment(out.getvalue(), policy.name)
    header = (f"# Policy: {policy.name} ({kind} metadata); standby pose, gains and both policy "
              "states from it.\n")
    return header + text, PolicyPlan(ref, kind, converted, obs_dim, notes)


def _pose_comment(text: str, policy: str) -> str:
    """Say where standby's pose now comes from, in the comment line above it."""
    lines = text.splitlines(keepends=True)
    for i, line in enumerate(lines):
        if line.lstrip().startswith("pose_segment_0:"):
            indent = line[: len(line) - len(line.lstrip())]
            comment = f"{indent}# The policy's default joint position ({policy}).\n"
            if i > 0 and lines[i - 1].lstrip().startswith("#"):
                lines[i - 1] = comment
            else:
                lines.insert(i, comment)
            break
    return "".join(lines)


def _flow_names(names: tuple[str, ...]) -> CommentedSeq:
    seq = CommentedSeq(names)
    seq.fa.set_flow_style()
    return seq


__all__ = ["POLICY_STATES", "PolicyPlan", "apply_policy", "read_policy"]
