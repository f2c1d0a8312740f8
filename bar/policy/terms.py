"""Observation terms: what a policy sees, one named block at a time.

A term reads a :class:`Frame` (the robot's state in the policy's joint order, the IMU, the
last action, the episode time) and writes its raw values into a slice of the observation
vector; :class:`~bar.policy.observation.ObservationPacker` then clips, scales and stacks
history. Built-in terms:

=========================  =====  ==========================================================
name                       size   values
=========================  =====  ==========================================================
``base_angular_velocity``  3      IMU gyro, base frame (rad/s)
``projected_gravity``      3      gravity direction in the base frame, unit vector
``joint_position``         n      q − q_default (rad), action order
``joint_velocity``         n      dq (rad/s), action order
``last_action``            n      the previous raw action (0 after a reset)
``base_linear_velocity``   3      base linear velocity in the base frame (m/s), from the
                                  base state (``needs_base_velocity``)
``heading``                1      base yaw in the world (rad), from the IMU orientation
``velocity_command``       k      the command; params ``components`` (default
                                  ``[vx, vy, yaw_rate]``: any order, any subset)
``phase_clock``            2      [sin 2πt/T, cos 2πt/T]; params ``period_s`` (T, default 1)
``gait_phase``             2      [sin, cos](2πt/T), zero while standing; params
                                  ``period_s``, ``stand_below`` (|v_xy| + |ω_z|; none: never)
``foot_phase``             m      sin or cos of one phase per foot (holosoma); params
                                  ``function``, ``period_s``, ``offsets``, ``stand_below``
``reference_motion``       n/2n   reference joint positions at t (LeRobot dataset);
                                  params ``include_velocity``, ``relative`` (minus q_default)
``song_goal``              K·L    keys that must be down at t, t+dt, … (MIDI song);
                                  params ``lookahead`` (steps, L−1), ``first_note``, ``keys``
=========================  =====  ==========================================================

**Adding a term** without editing bar: subclass :class:`ObservationTerm` and either call
:func:`register_term` before the policy is loaded, or expose it through the
``bar.observation_terms`` entry-point group::

    [project.entry-points."bar.observation_terms"]
    base_height = "acme_bar.terms:BaseHeight"
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from bar.policy.errors import PolicyError
from bar.policy.metadata import ObservationTermSpec
from bar.suggest import did_you_mean

ENTRY_POINT_GROUP = "bar.observation_terms"
F64 = NDArray[np.float64]


@dataclass(slots=True)
class Frame:
    """Everything a term may read for one policy step (policy joint order)."""

    position: F64
    velocity: F64
    orientation: F64
    """Base orientation quaternion (w, x, y, z)."""
    angular_velocity: F64
    last_action: F64
    velocity_command: F64
    """[vx (m/s), vy (m/s), yaw rate (rad/s)], base frame."""
    base_linear_velocity: F64 = field(default_factory=lambda: np.zeros(3))
    """Base linear velocity (m/s) in the base frame: MuJoCo's base body in simulation, the
    configured state-estimate topic on a robot (see :mod:`bar.policy.base_state`)."""
    time: float = 0.0
    """Seconds since the episode started (activation, or the runner's reset)."""

    @classmethod
    def zeros(cls, n: int) -> Frame:
        """A frame for ``n`` joints, at rest and upright."""
        return cls(np.zeros(n), np.zeros(n), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3),
                   np.zeros(n), np.zeros(3), np.zeros(3))


@dataclass
class TermContext:
    """What a term is built with."""

    joint_names: tuple[str, ...]
    """Policy (action) order."""
    default_position: F64
    policy_dt: float
    providers: Mapping[str, Any] = field(default_factory=dict)
    """Data sources by name: ``reference_motion``, ``song`` (see :mod:`bar.policy.inputs`)."""


class ObservationTerm(ABC):
    """One observation term. ``compute`` writes ``size`` raw values into ``out``."""

    name: ClassVar[str] = ""
    needs_imu: ClassVar[bool] = False
    """Whether the term reads the IMU (a runner waits for /imu/data before stepping)."""
    needs_base_velocity: ClassVar[bool] = False
    """Whether the term reads ``Frame.base_linear_velocity`` (a base-state source is
    required: refused where none is configured)."""

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        self.spec = spec
        self.context = context
        self.params = dict(spec.params)

    @property
    @abstractmethod
    def size(self) -> int:
        """Values per step."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget internal state (start of an episode)."""

    @abstractmethod
    def compute(self, frame: Frame, out: F64) -> None:
        """Write this step's raw values into ``out`` (length ``size``)."""

    def param(self, key: str, default: Any) -> Any:
        """A term parameter, or ``default``."""
        return self.params.get(key, default)


# ------------------------------------------------------------------- built-in
class BaseAngularVelocity(ObservationTerm):
    """IMU angular velocity in the base frame."""

    name = "base_angular_velocity"
    needs_imu = True
    size = 3

    def compute(self, frame: Frame, out: F64) -> None:
        out[:] = frame.angular_velocity


class ProjectedGravity(ObservationTerm):
    """The world's −z axis seen from the base: (0, 0, −1) when upright."""

    name = "projected_gravity"
    needs_imu = True
    size = 3

    def compute(self, frame: Frame, out: F64) -> None:
        w, x, y, z = frame.orientation.tolist()
        # R(q)^T @ (0, 0, -1): minus the third row of R.
        out[0] = -2.0 * (x * z - w * y)
        out[1] = -2.0 * (y * z + w * x)
        out[2] = 2.0 * (x * x + y * y) - 1.0


class JointPosition(ObservationTerm):
    """Joint positions relative to the default position."""

    name = "joint_position"

    @property
    def size(self) -> int:
        return len(self.context.joint_names)

    def compute(self, frame: Frame, out: F64) -> None:
        np.subtract(frame.position, self.context.default_position, out=out)


class JointVelocity(ObservationTerm):
    """Joint velocities."""

    name = "joint_velocity"

    @property
    def size(self) -> int:
        return len(self.context.joint_names)

    def compute(self, frame: Frame, out: F64) -> None:
        out[:] = frame.velocity


class LastAction(ObservationTerm):
    """The previous raw action (before scaling)."""

    name = "last_action"

    @property
    def size(self) -> int:
        return len(self.context.joint_names)

    def compute(self, frame: Frame, out: F64) -> None:
        out[:] = frame.last_action


class BaseLinearVelocity(ObservationTerm):
    """The base's linear velocity in the base frame (IsaacLab/mjlab ``base_lin_vel``)."""

    name = "base_linear_velocity"
    needs_base_velocity = True
    size = 3

    def compute(self, frame: Frame, out: F64) -> None:
        out[:] = frame.base_linear_velocity


class Heading(ObservationTerm):
    """The base's yaw in the world frame (rad, in (-π, π])."""

    name = "heading"
    needs_imu = True
    size = 1

    def compute(self, frame: Frame, out: F64) -> None:
        w, x, y, z = frame.orientation.tolist()
        out[0] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


COMMAND_COMPONENTS: dict[str, int] = {
    "vx": 0, "lin_vel_x": 0, "vy": 1, "lin_vel_y": 1,
    "yaw_rate": 2, "wz": 2, "ang_vel_z": 2, "ang_vel_yaw": 2,
}
"""Names of the velocity command's components (bar's, and IsaacLab/holosoma's range keys)."""


def command_components(params: Mapping[str, Any]) -> list[int]:
    """Indices into [vx, vy, yaw_rate] that ``params['components']`` names, in its order."""
    names = params.get("components", ["vx", "vy", "yaw_rate"])
    if not isinstance(names, list) or not names:
        raise PolicyError(f"velocity_command components {names!r} must be a non-empty list")
    out = []
    for name in names:
        if name not in COMMAND_COMPONENTS:
            raise PolicyError(f"velocity_command component {name!r} is not one of "
                              f"{', '.join(COMMAND_COMPONENTS)}")
        out.append(COMMAND_COMPONENTS[name])
    return out


class VelocityCommand(ObservationTerm):
    """The commanded base velocity, components in the order ``params.components`` gives."""

    name = "velocity_command"

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        super().__init__(spec, context)
        self.index = np.array(command_components(self.params), dtype=np.intp)
        self._values = np.zeros(len(self.index))

    @property
    def size(self) -> int:
        return len(self.index)

    def compute(self, frame: Frame, out: F64) -> None:
        # ``out`` may be the float32 ONNX input itself; np.take's out must match dtypes.
        np.take(frame.velocity_command, self.index, out=self._values)
        out[:] = self._values


def _stand_below(term: ObservationTerm, default: float | None) -> float | None:
    value = term.param("stand_below", default)
    if value is None:
        return None
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise PolicyError(f"{term.name} stand_below is {value}; it must be >= 0")
    return value


def _period(term: ObservationTerm, default: float) -> float:
    period = float(term.param("period_s", default))
    if not (math.isfinite(period) and period > 0):
        raise PolicyError(f"{term.name} period_s is {period}; it must be > 0")
    return period


class GaitPhase(ObservationTerm):
    """[sin, cos] of the episode time over ``period_s``; zeros while the command says stand.

    Standing is |(vx, vy)| + |yaw rate| <= ``stand_below`` (unitree_rl_mjlab's ``phase``
    observation uses 0.1); without ``stand_below`` the clock always runs.
    """

    name = "gait_phase"
    size = 2

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        super().__init__(spec, context)
        self.omega = 2.0 * math.pi / _period(self, 1.0)
        self.stand_below = _stand_below(self, None)

    def compute(self, frame: Frame, out: F64) -> None:
        c = frame.velocity_command
        if self.stand_below is not None and \
                math.hypot(c[0], c[1]) + abs(c[2]) <= self.stand_below:
            out[:] = 0.0
            return
        phase = self.omega * frame.time
        out[0] = math.sin(phase)
        out[1] = math.cos(phase)


class FootPhase(ObservationTerm):
    """One phase per foot, advanced by 2π·policy_dt/period_s each step (holosoma's loco).

    Starts at ``offsets`` (default [0, π]) and wraps to [-π, π). While the command is
    below ``stand_below`` (|(vx, vy)| and |yaw rate| both) every phase is held at π; when
    the command rises again the phases restart from ``offsets``. ``function`` says which
    of sin or cos the term gives (holosoma observes both, as two terms).
    """

    name = "foot_phase"

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        super().__init__(spec, context)
        function = self.param("function", "sin")
        if function not in ("sin", "cos"):
            raise PolicyError(f"foot_phase function {function!r} must be 'sin' or 'cos'")
        self.function = np.sin if function == "sin" else np.cos
        self.step = 2.0 * math.pi * context.policy_dt / _period(self, 1.0)
        self.offsets = np.asarray(self.param("offsets", [0.0, math.pi]), dtype=float)
        if self.offsets.ndim != 1 or not self.offsets.size:
            raise PolicyError("foot_phase offsets must be a non-empty list of angles")
        self.stand_below = _stand_below(self, 0.01)
        self.phase = self.offsets.copy()
        self.standing = False

    @property
    def size(self) -> int:
        return int(self.offsets.size)

    def reset(self) -> None:
        self.phase[:] = self.offsets
        self.standing = False

    def compute(self, frame: Frame, out: F64) -> None:
        phase = self.phase
        phase += self.step
        np.fmod(phase + math.pi, 2.0 * math.pi, out=phase)
        phase -= math.pi
        c = frame.velocity_command
        low = self.stand_below
        if low is not None and math.hypot(c[0], c[1]) < low and abs(c[2]) < low:
            phase[:] = math.pi
            self.standing = True
        elif self.standing:
            phase[:] = self.offsets
            self.standing = False
        self.function(phase, out=out)


class PhaseClock(ObservationTerm):
    """A clock of period ``period_s``: [sin, cos] of the phase."""

    name = "phase_clock"
    size = 2

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        super().__init__(spec, context)
        period = float(self.param("period_s", 1.0))
        if not (math.isfinite(period) and period > 0):
            raise PolicyError(f"phase_clock period_s is {period}; it must be > 0")
        self.omega = 2.0 * math.pi / period

    def compute(self, frame: Frame, out: F64) -> None:
        phase = self.omega * frame.time
        out[0] = math.sin(phase)
        out[1] = math.cos(phase)


class ReferenceMotion(ObservationTerm):
    """Reference joint positions (and velocities) at the episode time, from a provider."""

    name = "reference_motion"

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        super().__init__(spec, context)
        provider = context.providers.get("reference_motion")
        if provider is None:
            raise PolicyError(
                "observation term reference_motion needs a reference motion: set "
                "inputs.reference_motion.dataset to a LeRobot dataset directory"
            )
        self.provider = provider
        self.include_velocity = bool(self.param("include_velocity", False))
        self.relative = bool(self.param("relative", False))
        self._n = len(context.joint_names)

    @property
    def size(self) -> int:
        return self._n * (2 if self.include_velocity else 1)

    def compute(self, frame: Frame, out: F64) -> None:
        n = self._n
        self.provider.sample(frame.time, out[:n], out[n:] if self.include_velocity else None)
        if self.relative:
            out[:n] -= self.context.default_position


class SongGoal(ObservationTerm):
    """Which piano keys must be down now and over the next ``lookahead`` policy steps."""

    name = "song_goal"

    def __init__(self, spec: ObservationTermSpec, context: TermContext) -> None:
        super().__init__(spec, context)
        provider = context.providers.get("song")
        if provider is None:
            raise PolicyError(
                "observation term song_goal needs a song: set inputs.song.midi to a MIDI file"
            )
        self.provider = provider
        self.lookahead = int(self.param("lookahead", 0))
        if self.lookahead < 0:
            raise PolicyError(f"song_goal lookahead is {self.lookahead}; it must be >= 0")
        self.first_note = int(self.param("first_note", provider.first_note))
        self.keys = int(self.param("keys", provider.keys))
        if (self.first_note, self.keys) != (provider.first_note, provider.keys):
            raise PolicyError(
                f"song_goal covers notes {self.first_note}..{self.first_note + self.keys - 1}; "
                f"the song provider covers {provider.first_note}.."
                f"{provider.first_note + provider.keys - 1}"
            )

    @property
    def size(self) -> int:
        return self.keys * (self.lookahead + 1)

    def compute(self, frame: Frame, out: F64) -> None:
        dt = self.context.policy_dt
        k = self.keys
        for j in range(self.lookahead + 1):
            self.provider.goal_at(frame.time + j * dt, out[j * k:(j + 1) * k])


BUILTIN_TERMS: dict[str, type[ObservationTerm]] = {
    cls.name: cls
    for cls in (BaseAngularVelocity, ProjectedGravity, JointPosition, JointVelocity, LastAction,
                BaseLinearVelocity, Heading, VelocityCommand, PhaseClock, GaitPhase, FootPhase,
                ReferenceMotion, SongGoal)
}
_registered: dict[str, type[ObservationTerm]] = {}


def register_term(name: str, cls: type[ObservationTerm]) -> None:
    """Make ``cls`` available as observation term ``name`` (overrides nothing built in)."""
    if name in BUILTIN_TERMS:
        raise PolicyError(f"observation term {name!r} is built into bar; choose another name")
    if not (isinstance(cls, type) and issubclass(cls, ObservationTerm)):
        raise PolicyError(f"observation term {name!r}: {cls!r} is not an ObservationTerm")
    _registered[name] = cls


def _from_entry_points(name: str) -> type[ObservationTerm] | None:
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name:
            try:
                cls = ep.load()
            except Exception as exc:
                raise PolicyError(
                    f"observation term {name!r} from entry point {ep.value} failed to load: "
                    f"{type(exc).__name__}: {exc}"
                ) from None
            register_term(name, cls)
            return cls  # type: ignore[no-any-return]
    return None


def known_terms() -> list[str]:
    """Every term name that resolves: built in, registered, or from an entry point."""
    names = set(BUILTIN_TERMS) | set(_registered)
    names |= {ep.name for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return sorted(names)


def term_class(name: str) -> type[ObservationTerm]:
    """The class of term ``name``; an unknown name lists the known ones."""
    cls = BUILTIN_TERMS.get(name) or _registered.get(name) or _from_entry_points(name)
    if cls is None:
        known = known_terms()
        hint = did_you_mean(name, known)
        raise PolicyError(
            f"unknown observation term {name!r}{hint} (known: {', '.join(known)}); add one "
            f"with bar.policy.register_term or the {ENTRY_POINT_GROUP} entry-point group"
        )
    return cls


def static_size(spec: ObservationTermSpec, n_joints: int) -> int | None:
    """A term's size from its spec alone (no data sources); None when it cannot be told."""
    per_joint = ("joint_position", "joint_velocity", "last_action")
    if spec.name in per_joint:
        return n_joints
    if spec.name == "reference_motion":
        return n_joints * (2 if spec.params.get("include_velocity") else 1)
    if spec.name == "velocity_command":
        try:
            return len(command_components(spec.params))
        except PolicyError:
            return None
    if spec.name == "foot_phase":
        offsets = spec.params.get("offsets", [0.0, math.pi])
        return len(offsets) if isinstance(offsets, list) and offsets else None
    if spec.name == "song_goal":
        return int(spec.params.get("keys", 88)) * (int(spec.params.get("lookahead", 0)) + 1)
    try:
        cls = term_class(spec.name)
    except PolicyError:
        return None
    size = cls.__dict__.get("size")
    return size if isinstance(size, int) else None


def build_term(spec: ObservationTermSpec, context: TermContext) -> ObservationTerm:
    """Create the term ``spec`` names and check its size against ``spec.size``."""
    term = term_class(spec.name)(spec, context)
    if spec.size is not None and spec.size != term.size:
        raise PolicyError(
            f"observation term {spec.name} declares size {spec.size}; it computes {term.size} "
            "values"
        )
    return term
