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
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.fast_numpy import copyto, dot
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
        self.step: Callable[[float], F64 | None] = self._compile()
        """``step(time)``: pack, infer, map; the target-order position targets (the same
        array, :attr:`target_position`, every step), or None if the action is non-finite
        (then nothing is mapped and ``last_action`` keeps the last finite action)."""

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
        frame = self.frame
        if self._identity:
            copyto(frame.position, position)
            copyto(frame.velocity, velocity)
        else:
            position.take(self.target_to_policy, None, frame.position, "clip")
            velocity.take(self.target_to_policy, None, frame.velocity, "clip")

    def _compile(self) -> Callable[[float], F64 | None]:
        """:meth:`step` as one closure over preallocated arrays and bound callables.

        Every array it touches is allocated here, once; each step runs the packer's bound
        pass, one IOBinding run, one finite check and three or four ufuncs with ``out``,
        looking up no attribute (tested: a step allocates no array).
        """
        frame = self.frame
        packer = self.packer
        model = self.model
        pack: Callable[[], object]
        pack = packer.pack_bound if packer.pack_bound is not None \
            else partial(packer.pack, frame)
        infer: Callable[[], Any] = model.run
        raw: NDArray[np.float32] | None = None
        if model.run_bound is not None and model.bound_action is not None:
            infer, raw = model.run_bound, model.bound_action
        # else no IOBinding (a float64 model): ``run`` returns the session's output array
        action = self.action
        target = self.target_position
        scale, offset = self.target_scale, self.target_offset
        low, high = self.target_clip if self.target_clip is not None else (None, None)
        perm = None if self._identity else self.policy_to_target
        isfinite, total = math.isfinite, _sum
        # The finite check of the bound action: a dot with ones into a 0-d array sums it
        # (NaN and ±inf carry through) allocating nothing; np.add.reduce allocates its
        # reduction machinery (~0.9 kB) and costs ~2 µs more.
        ones = np.ones(len(action), dtype=np.float32)
        sum_out = np.zeros((), dtype=np.float32)
        multiply, add = np.multiply, np.add
        maximum, minimum = np.maximum, np.minimum

        def step(time: float) -> F64 | None:
            frame.time = time
            pack()
            out: NDArray[np.float32]
            if raw is None:
                out = infer()
            else:
                infer()
                out = raw
            if not isfinite(total(out) if raw is None else dot(raw, ones, sum_out)):
                self.non_finite += 1
                return None
            copyto(action, out)
            if perm is None:
                multiply(action, scale, target)
            else:
                action.take(perm, None, target, "clip")
                multiply(target, scale, target)
            add(target, offset, target)
            if low is not None and high is not None:
                maximum(target, low, out=target)
                minimum(target, high, out=target)
            self.steps += 1
            return target

        return step
