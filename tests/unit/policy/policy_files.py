"""ONNX policies the tests build with onnx.helper: linear maps whose output is known."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import onnx
from numpy.typing import NDArray

from bar.policy.build import mlp_policy
from bar.policy.metadata import METADATA_KEY, PolicyMetadata

JOINTS = ("hip_pitch", "knee", "shoulder_roll", "elbow")
N = len(JOINTS)


def metadata(**overrides: Any) -> PolicyMetadata:
    """Metadata for JOINTS: observe joint_position and last_action (2N values)."""
    data: dict[str, Any] = {
        "joint_names": list(JOINTS),
        "default_joint_position": [0.1, -0.6, 0.25, 1.2],
        "action_scale": [0.25, 0.5, 0.25, 1.0],
        "stiffness": [100.0, 80.0, 40.0, 15.0],
        "damping": [4.0, 3.0, 1.5, 0.5],
        "policy_dt": 0.02,
        "observations": [{"name": "joint_position"}, {"name": "last_action"}],
    }
    data.update(overrides)
    return PolicyMetadata.model_validate(data)


def linear(weights: NDArray[Any], bias: NDArray[Any] | None = None,
           props: Mapping[str, str] | None = None, clip: float | None = None) -> onnx.ModelProto:
    """actions = obs @ weights + bias."""
    weights = np.asarray(weights, dtype=float)
    b = np.zeros(weights.shape[1]) if bias is None else np.asarray(bias, dtype=float)
    return mlp_policy([(weights, b)], clip=clip, metadata=props)  # type: ignore[return-value]


def save(model: onnx.ModelProto, path: Path, external: bool = False) -> Path:
    """Write ``model``; with ``external`` its weights go to ``<path>.data``."""
    if external:
        onnx.save_model(model, str(path), save_as_external_data=True,
                        all_tensors_to_one_file=True, location=path.name + ".data",
                        size_threshold=0)
    else:
        onnx.save_model(model, str(path))
    return path


def bar_policy(path: Path, meta: PolicyMetadata | None = None,
               weights: NDArray[Any] | None = None, bias: Sequence[float] | None = None,
               external: bool = False) -> Path:
    """A policy with bar's metadata; by default actions = 0.5 · joint_position term."""
    meta = meta or metadata()
    obs_dim = _obs_dim(meta)
    if weights is None:
        weights = np.zeros((obs_dim, len(meta.joint_names)))
        weights[: len(meta.joint_names)] = 0.5 * np.eye(len(meta.joint_names))
    model = linear(weights, None if bias is None else np.asarray(bias),
                   {METADATA_KEY: meta.to_json()})
    return save(model, path, external)


def _obs_dim(meta: PolicyMetadata) -> int:
    n = len(meta.joint_names)
    natural = {"joint_position": n, "joint_velocity": n, "last_action": n,
               "base_angular_velocity": 3, "projected_gravity": 3, "velocity_command": 3,
               "phase_clock": 2}
    return sum((t.size or natural[t.name]) * t.history for t in meta.observations)
