"""``bar/RLPolicyController``: a policy evaluated inside the control loop.

With ``observation_dim`` and ``action_dim`` both 0 the policy is the seed's
ConstantHoldPolicy (zero action), so the robot holds ``default_joint_position`` every
tick. With both > 0, ``policy`` names an ONNX file (relative to the robot file) that
describes itself (:mod:`bar.policy.metadata`); at configure time — never in ``update()`` —
the file's metadata is checked against these params (joints, default position, action
scale, gains, dimensions) and the control rate (``policy_dt`` must be a whole number of
ticks), and one onnxruntime session is created (one intra-op thread).

Every ``policy_dt`` (every *k*-th tick, starting with the first tick after activation)
the observation is packed from the measured state and the IMU on ``imu_topic``, the
policy runs, and position = q_default + action_scale · action; between inferences the
last targets are held. Velocity and effort are 0, stiffness and damping the per-joint
gains. A non-finite action is never written: ``update()`` returns ERROR and the manager
falls back (to damping) in the same cycle.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from bar.control import DAMPING, POSITION, STIFFNESS, VELOCITY, ControllerKind, ReturnType
from bar.controllers.mode_controller import ModeController
from bar.controllers.params import ControllerParams
from bar.fast_numpy import copyto
from bar.msgs import Imu, Twist
from bar.policy import ConstantHoldPolicy, Policy
from bar.policy.base_state import BaseState, base_state_source, missing_base_state
from bar.policy.command import command_of
from bar.policy.errors import PolicyError
from bar.policy.inputs import PolicyInputsSpec
from bar.topics import IMU, SIM_BASE_STATE, VELOCITY_COMMAND
from bar.transport import RealtimeBuffer

if TYPE_CHECKING:
    from bar.policy.engine import PolicyEngine

POLICY_VECTORS = ("default_joint_position", "action_scale", "stiffness", "damping")


class RLPolicyParams(ControllerParams):
    """Parameters of ``bar/RLPolicyController``."""

    per_joint = POLICY_VECTORS
    pose_fields = ("default_joint_position",)
    stiffness_fields = ("stiffness",)
    damping_fields = ("damping",)

    default_joint_position: list[float] = Field(
        description="q_default (rad): observation offset and pos_cmd = q_default + scale * a."
    )
    action_scale: list[float] = Field(description="Per-joint action scale (rad per unit).")
    stiffness: list[float] = Field(description="Per-joint K_p (N m/rad) written every tick.")
    damping: list[float] = Field(description="Per-joint K_d (N m s/rad) written every tick.")
    observation_dim: int = Field(
        default=0, ge=0, le=1_000_000, description="0 → ConstantHoldPolicy; at most 10⁶."
    )
    action_dim: int = Field(
        default=0, ge=0, le=1_000_000, description="0 → ConstantHoldPolicy; at most 10⁶."
    )
    imu_topic: str = Field(default=IMU.name, description="Where the IMU is read from.")
    base_state_topic: str | None = Field(
        default=None,
        description="bar: the state estimator's BaseState topic, for base_linear_velocity; "
                    "none: the simulator's (/sim/base_state).",
    )
    velocity_command_topic: str = Field(
        default=VELOCITY_COMMAND.name,
        description="bar: where the velocity command (Twist) comes from; once one arrived it "
                    "replaces inputs.velocity_command.",
    )
    policy: str | None = Field(
        default=None, description="bar: the ONNX policy file, relative to the robot file."
    )
    inputs: PolicyInputsSpec = Field(
        default_factory=PolicyInputsSpec,
        description="bar: velocity command, reference motion and song of the policy's terms.",
    )

    def issues(self) -> list[tuple[str, str]]:
        out = super().issues()
        n = len(self.joints)
        if self.action_dim not in (0, n):
            out.append(("action_dim", f"action_dim is {self.action_dim}; joints has {n}"))
        if (self.observation_dim == 0) != (self.action_dim == 0):
            out.append(
                ("observation_dim",
                 "observation_dim and action_dim must both be 0 (ConstantHoldPolicy) or both > 0")
            )
        elif self.observation_dim > 0 and not self.policy:
            out.append(("policy", "observation_dim/action_dim > 0 need a policy: give the ONNX "
                                  "file in policy (or set both dims to 0 for ConstantHoldPolicy)"))
        elif self.observation_dim == 0 and self.policy:
            out.append(("policy", f"policy {self.policy} is given but observation_dim and "
                                  "action_dim are 0 (ConstantHoldPolicy); give the policy's "
                                  "dimensions"))
        for key in ("stiffness", "damping"):
            if any(v < 0 for v in getattr(self, key)):
                out.append((key, f"{key} values must be >= 0"))
        return out

    def policy_path(self, base_dir: Path | None) -> Path | None:
        """The policy file, resolved against the robot file's directory."""
        if not self.policy:
            return None
        path = Path(self.policy)
        return path if path.is_absolute() or base_dir is None else base_dir / path


def onnx_problems(params: RLPolicyParams, base_dir: Path, update_rate: float,
                  name: str = "rl_policy_controller") -> list[tuple[str, str]]:
    """(param, message) for everything wrong between ``params`` and its ONNX file."""
    from bar.policy.checks import params_problems, prepare, tick_problem

    path = params.policy_path(base_dir)
    if path is None:
        return []
    try:
        prepared = prepare(path, params.inputs, base_dir)
    except PolicyError as exc:
        return [("policy", str(exc))]
    meta = prepared.metadata
    source = path.name
    out: list[tuple[str, str]] = []
    if params.observation_dim and prepared.observation_dim != params.observation_dim:
        layout = ", ".join(f"{t}×{s}" + (f"×{h}" if h > 1 else "")
                           for t, s, h in prepared.labels)
        out.append(("observation_dim", f"observation_dim is {params.observation_dim}; {source} "
                                       f"packs {prepared.observation_dim} ({layout})"))
    if params.action_dim and meta.action_dim != params.action_dim:
        out.append(("action_dim", f"action_dim is {params.action_dim}; {source} gives "
                                  f"{meta.action_dim} actions"))
    if problem := tick_problem(meta.policy_dt, update_rate):
        out.append(("policy", f"{source}: {problem}"))
    vectors = {k: getattr(params, k) for k in POLICY_VECTORS}
    out += params_problems(meta, params.joints, vectors, name, source, prepared.reading.where)
    return out


class RLPolicyController(ModeController):
    """Runs a :class:`~bar.policy.Policy` or an ONNX policy and maps its action to MIT commands."""

    Params = RLPolicyParams
    kind = ControllerKind.POLICY
    params: RLPolicyParams

    def make_policy(self) -> Policy:
        """The Policy to run when no ONNX file is given; subclasses may override this seam."""
        p = self.params
        if p.observation_dim == 0 and p.action_dim == 0:
            return ConstantHoldPolicy(len(p.joints))
        raise PolicyError(f"{self.name}: observation_dim/action_dim > 0 need a policy file")

    def on_configure(self) -> ReturnType:
        p = self.params
        self.engine: PolicyEngine | None = None
        self.ticks_per_step = 1
        try:
            if p.policy:
                self._configure_onnx()
            else:
                self.policy = self.make_policy()
        except PolicyError as exc:
            self.log.error("%s: %s", self.name, exc)
            return ReturnType.ERROR
        self.default_position = np.asarray(p.default_joint_position, dtype=float)
        self.action_scale = np.asarray(p.action_scale, dtype=float)
        self.observation = np.zeros(self.policy.observation_dim if self.engine is None else 0)
        self._row = np.zeros((len(p.joints), 5))
        self._row[:, STIFFNESS] = p.stiffness
        self._row[:, DAMPING] = p.damping
        self._row_position = self._row[:, POSITION]
        empty = np.zeros((0, 3))
        self._state_views = (empty, empty[:, POSITION], empty[:, VELOCITY])
        self._scratch = np.zeros(len(p.joints))
        self.imu: RealtimeBuffer[Imu] = RealtimeBuffer()
        self._imu_sub = self.context.bus.subscribe(p.imu_topic, self.imu.write, IMU.qos)
        self.base_state: RealtimeBuffer[BaseState] = RealtimeBuffer()
        self.velocity_command: RealtimeBuffer[Twist] = RealtimeBuffer()
        self._command_sub = self.context.bus.subscribe(
            p.velocity_command_topic, self.velocity_command.write, VELOCITY_COMMAND.qos)
        self._base_sub = None
        if self.engine is not None and self.engine.needs_base_velocity:
            self._base_sub = self.context.bus.subscribe(
                base_state_source(p.base_state_topic), self.base_state.write, SIM_BASE_STATE.qos)
        self.failure = ""
        """Why ``update()`` last returned ERROR (empty if it never did)."""
        return ReturnType.OK

    def _configure_onnx(self) -> None:
        from bar.policy.checks import policy_ticks
        from bar.policy.engine import PolicyEngine
        from bar.policy.inputs import build_providers
        from bar.policy.onnx_model import OnnxPolicyModel

        p = self.params
        base_dir = self.context.base_dir or Path.cwd()
        problems = onnx_problems(p, base_dir, self.context.update_rate, self.name)
        if problems:
            raise PolicyError("; ".join(f"{key}: {msg}" for key, msg in problems))
        path = p.policy_path(base_dir)
        assert path is not None
        from bar.policy.engine import load_metadata

        meta = load_metadata(path).metadata
        assert meta is not None
        providers = build_providers(p.inputs, base_dir, tuple(meta.joint_names), meta.policy_dt)
        engine = PolicyEngine(meta, OnnxPolicyModel(path), p.joints, providers, self.name)
        engine.frame.velocity_command[:] = p.inputs.velocity_command
        self.engine = engine
        ticks = policy_ticks(meta.policy_dt, self.context.update_rate)
        assert ticks is not None
        self.ticks_per_step = ticks
        self.policy = ConstantHoldPolicy(len(p.joints))  # the ``policy`` attribute stays a Policy
        self.log.info("%s: %s, %d observations, an inference every %d ticks (%g s)", self.name,
                      path.name, engine.observation_dim, ticks, meta.policy_dt)

    def on_activate(self) -> ReturnType:
        self.policy.reset()
        self._tick = 0
        self._t0 = 0.0
        engine = self.engine
        if engine is not None:
            if engine.needs_imu and self.imu.read() is None:
                self.log.error("%s: the policy reads the IMU and nothing was published on %s",
                               self.name, self.params.imu_topic)
                return ReturnType.ERROR
            if engine.needs_base_velocity and self.base_state.read() is None:
                self.log.error("%s: %s", self.name,
                               missing_base_state(self.params.base_state_topic))
                return ReturnType.ERROR
            engine.reset()
            copyto(self._row_position, engine.target_position)
            self._state_columns()
        return ReturnType.OK

    def on_cleanup(self) -> ReturnType:
        self._imu_sub.close()
        self._command_sub.close()
        if self._base_sub is not None:
            self._base_sub.close()
        return ReturnType.OK

    def _state_columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(state, its position column, its velocity column): views made once per loan.

        The manager loans ``self.state`` at activation; the views are remade only when the
        array is another one, so an inference tick makes no view (a view is an allocation).
        """
        state = self.state
        views = self._state_views
        if views[0] is not state:
            views = (state, state[:, POSITION], state[:, VELOCITY])
            self._state_views = views
        return views

    def update(self, time: float, period: float) -> ReturnType:
        engine = self.engine
        if engine is None:
            action = self.policy.act(self.observation)
            np.multiply(self.action_scale, action, out=self._scratch)
            self._scratch += self.default_position
            copyto(self._row_position, self._scratch)
            copyto(self.command, self._row)
            return ReturnType.OK
        tick = self._tick
        self._tick = tick + 1
        if tick % self.ticks_per_step == 0:
            if tick == 0:
                self._t0 = time
            _, position, velocity = self._state_columns()
            engine.set_state(position, velocity)
            frame = engine.frame
            imu = self.imu.read()
            if imu is not None:
                copyto(frame.orientation, imu.orientation)
                copyto(frame.angular_velocity, imu.angular_velocity)
            command = self.velocity_command.read()
            if command is not None:
                command_of(command, frame.velocity_command)
            if engine.needs_base_velocity:
                base = self.base_state.read()
                if base is not None:
                    copyto(frame.base_linear_velocity, base.linear_velocity)
            target = engine.step(time - self._t0)
            if target is None:
                self.failure = (f"{self.name}: the policy returned a non-finite action at "
                                f"t = {time:.3f} s; not written")
                self.log.error("%s", self.failure)
                return ReturnType.ERROR
            copyto(self._row_position, target)
        copyto(self.command, self._row)
        return ReturnType.OK
