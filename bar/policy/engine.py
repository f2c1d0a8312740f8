"""One policy step, the same in both tiers: pack the observation, infer, map the action.

:class:`PolicyEngine` is what RLPolicyController (in the control loop) and the policy
runner (``bar policy run``, another process) both run, so a policy behaves the same in
either. The controller's joints may be in another order than the policy's: actions are
mapped by name, once, into index arrays.

``step`` returns the joint position targets in the *target* order::

    position = offset + action_scale · action

(``offset`` is ``action_offset`` when the metadata gives one, else
``default_joint_position``)

and keeps the raw action as the next step's ``last_action``. A non-finite action is never
mapped: ``step`` returns None and the caller keeps a safe command.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.policy.errors import PolicyError
from bar.policy.metadata import PolicyMetadata
from bar.policy.observation import ObservationPacker, packed_frame
from bar.policy.onnx_model import OnnxPolicyModel
from bar.policy.readers import MetadataReading
from bar.policy.terms import TermContext

F64 = NDArray[np.float64]
_sum = np.add.reduce  # the ufunc's method: ndarray.sum's Python wrapper costs ~1 µs more


def load_metadata(path: str | Path) -> MetadataReading:
    """Read the metadata of a policy file; raise :class:`PolicyError` if it is unusable."""
    from bar.policy.policy_file import read_metadata

    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"policy file {path} does not exist")
    try:
        reading = read_metadata(path)
    except Exception as exc:  # onnx raises DecodeError and friends
        raise PolicyError(f"{path} is not a readable ONNX file: {exc}") from None
    if not reading.ok:
        raise PolicyError(f"{path.name}: " + "; ".join(reading.problems))
    return reading


def joint_map(
    policy_joints: Sequence[str], target_joints: Sequence[str], what: str
) -> NDArray[np.intp]:
    """Index array ``perm`` with ``target[i] = policy[perm[i]]``; the same set is required."""
    policy_set, target_set = set(policy_joints), set(target_joints)
    if policy_set != target_set or len(policy_joints) != len(target_joints):
        missing = [j for j in target_joints if j not in policy_set]
        extra = [j for j in policy_joints if j not in target_set]
        parts = []
        if missing:
            parts.append(f"{what} has {missing} which the policy does not drive")
        if extra:
            parts.append(f"the policy drives {extra} which {what} does not list")
        if not parts:
            parts.append(f"the policy names {len(policy_joints)} joints; {what} has "
                         f"{len(target_joints)}")
        raise PolicyError("policy joints differ from " + what + ": " + "; ".join(parts))
    index = {j: i for i, j in enumerate(policy_joints)}
    return np.array([index[j] for j in target_joints], dtype=np.intp)


class PolicyEngine:
    """Packer + session + action map for one policy, all allocated here, once."""

    def __init__(
        self,
        metadata: PolicyMetadata,
        model: OnnxPolicyModel,
        target_joints: Sequence[str],
        providers: Mapping[str, Any] | None = None,
        target_name: str = "the controller",
    ) -> None:
        self.metadata = metadata
        self.model = model
        names = tuple(metadata.joint_names)
        n = len(names)
        self.default_position = np.asarray(metadata.default_joint_position, dtype=float)
        context = TermContext(names, self.default_position, metadata.policy_dt,
                              dict(providers or {}))
        self.packer = ObservationPacker(metadata.observations, context)
        model.check(self.packer.dim, n)
        model.bind(self.packer.output)
        self.needs_imu = self.packer.needs_imu
        self.needs_base_velocity = self.packer.needs_base_velocity
        self.frame, frame_data = packed_frame(n)
        self.packer.bind_frame(self.frame, frame_data)
        perm = joint_map(names, target_joints, target_name)
        self.policy_to_target = perm
        """Policy-order array ``a`` in target order: ``a[policy_to_target]``."""
        inverse = np.empty(n, dtype=np.intp)
        inverse[perm] = np.arange(n)
        self.target_to_policy = inverse
        """Target-order array ``x`` in policy order: ``x[target_to_policy]``."""
        self.target_default = self.default_position[perm]
        self.target_offset = np.asarray(metadata.offset, dtype=float)[perm]
        self.target_scale = np.asarray(metadata.action_scale, dtype=float)[perm]
        self.target_stiffness = np.asarray(metadata.stiffness, dtype=float)[perm]
        self.target_damping = np.asarray(metadata.damping, dtype=float)[perm]
        clip = metadata.action_clip
        self.target_clip: tuple[F64, F64] | None = None
        """Per-joint (low, high) bounds of the position target, target order; None: no clip."""
        if clip is not None:
            low = np.array([-np.inf if b is None else b[0] for b in clip])[perm]
            high = np.array([np.inf if b is None else b[1] for b in clip])[perm]
            self.target_clip = (low, high)
        self.action = self.frame.last_action
        """The last finite raw action, policy order (also the frame's ``last_action``)."""
        self._identity = bool(np.array_equal(perm, np.arange(n)))
        self.target_position = self.target_default.copy()
        """The last mapped position targets, target order."""
        self.steps = 0
        self.non_finite = 0

    @property
    def observation_dim(self) -> int:
        """Values packed per step."""
        return self.packer.dim

    @property
    def action_dim(self) -> int:
        """Actions per step."""
        return len(self.metadata.joint_names)

    def reset(self) -> None:
        """New episode: zero last action, history refills, terms reset."""
        self.packer.reset()
        self.action[:] = 0.0
        self.target_position[:] = self.target_default

    def set_state(self, position: F64, velocity: F64) -> None:
        """Copy measured joint state given in *target* order into the frame.

        ``ndarray.take`` with ``mode="clip"`` for every gather here: the indices are a
        permutation checked at construction; with the default mode numpy buffers ``out``
        (~3 µs a call instead of ~0.8), and ``np.take`` adds a Python wrapper.
        """
        if self._identity:
            np.copyto(self.frame.position, position)
            np.copyto(self.frame.velocity, velocity)
        else:
            position.take(self.target_to_policy, out=self.frame.position, mode="clip")
            velocity.take(self.target_to_policy, out=self.frame.velocity, mode="clip")

    def step(self, time: float) -> F64 | None:
        """Pack, infer, map; the target-order position targets, or None if non-finite."""
        frame = self.frame
        frame.time = time
        self.packer.pack(frame)
        raw = self.model.run()
        if not math.isfinite(_sum(raw)):
            self.non_finite += 1
            return None
        action = self.action
        np.copyto(action, raw)
        target = self.target_position
        if self._identity:
            np.multiply(action, self.target_scale, out=target)
        else:
            action.take(self.policy_to_target, out=target, mode="clip")
            np.multiply(target, self.target_scale, out=target)
        np.add(target, self.target_offset, out=target)
        if self.target_clip is not None:
            np.clip(target, self.target_clip[0], self.target_clip[1], out=target)
        self.steps += 1
        return self.target_position
