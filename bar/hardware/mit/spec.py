"""``hardware: {type: mit_can}`` — MIT-mode CAN motors through python-can.

Example (see ``configs/bar_lite_can.yaml`` for a whole robot)::

    hardware:
      type: mit_can
      interface: socketcan        # or pcan, slcan, gs_usb, virtual, ... (python-can names)
      bitrate: 1000000
      channels:                   # optional: per-bus interface, bitrate, python-can options
        can1: {interface: pcan, bitrate: 1000000}
      reply_timeout_ms: 20
      models:                     # optional: other ranges for a model, or a new model
        DM8009: {velocity_max: 40}
      motors:
        - {joint: left_knee, bus: can0, can_id: 0x04, reply_id: 0x14, model: DM10010L,
           direction: -1, zero_offset: 0.12}

Field checks (id ranges, interfaces, bitrates, model entries) run when the file is loaded;
the rest (every joint has exactly one motor of a known model, ids that clash on a bus,
joint ranges that fit the motor's ranges, timing that fits the control period, bus load)
run in :meth:`MitCanHardwareSpec.problems`, which ``bar validate`` calls, each problem
reported on its own; the driver refuses to be created with any of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field, field_validator

from bar.control.limits import JointLimits
from bar.hardware.mit.codec import ReplyFormat
from bar.hardware.mit.mapping import ModelSpec, Motor, MotorSpec, resolve_model, resolve_motor
from bar.hardware.mit.motors import MotorModel, known_models
from bar.hardware.mit.simulation_spec import SimulationSpec
from bar.spec import StrictSpec
from bar.suggest import did_you_mean

if TYPE_CHECKING:
    from bar.hardware.mit.driver import MitCanHardware

BITS_PER_FRAME = 125
"""Bits one standard 8-byte frame takes on the wire, with typical bit stuffing (111 without,
135 at worst): 1 Mbit/s carries about 8,000 such frames a second."""


def _check_interface(name: str) -> str:
    # python-can is imported for its list only when a file names an interface.
    from can.interfaces import VALID_INTERFACES

    if name not in VALID_INTERFACES:
        hint = did_you_mean(name, sorted(VALID_INTERFACES))
        raise ValueError(f"unknown python-can interface {name!r}{hint} "
                         f"(known: {', '.join(sorted(VALID_INTERFACES))})")
    return name


class ChannelSpec(StrictSpec):
    """One bus's own settings (absent: the hardware section's)."""

    interface: str | None = Field(default=None, description="python-can interface name.")
    bitrate: int | None = Field(default=None, ge=10_000, le=1_000_000, description="bit/s.")
    options: dict[str, Any] = Field(
        default_factory=dict, description="Passed to can.Bus as keyword arguments."
    )

    @field_validator("interface")
    @classmethod
    def _interface(cls, name: str | None) -> str | None:
        return None if name is None else _check_interface(name)


class MitCanHardwareSpec(StrictSpec):
    """The ``hardware:`` section for ``type: mit_can``."""

    type: Literal["mit_can"] = "mit_can"
    interface: str = Field(default="socketcan", description="python-can interface name.")
    bitrate: int = Field(
        default=1_000_000, ge=10_000, le=1_000_000,
        description="bit/s (classic CAN: at most 1 Mbit/s).",
    )
    channels: dict[str, ChannelSpec] = Field(
        default_factory=dict, description="Per-bus settings, by bus name (= python-can channel)."
    )
    reply_timeout_ms: float = Field(
        default=20.0, ge=0.1, le=1000,
        description="A motor silent this long (ms, [0.1, 1000]) is a fault.",
    )
    reply_window_ms: float = Field(
        default=1.0, gt=0, le=100,
        description="How long each tick waits for its replies after sending, ms, (0, 100].",
    )
    start_timeout_ms: float = Field(
        default=100.0, gt=0, le=10_000,
        description="Wait for answers to enter-motor-mode, per try, ms, (0, 10000].",
    )
    start_attempts: int = Field(
        default=3, ge=1, le=100, description="Tries of enter-motor-mode, [1, 100]."
    )
    send_timeout_ms: float = Field(
        default=0.5, ge=0, le=100,
        description="Longest a send may block on a full transmit queue, ms, [0, 100].",
    )
    simulate: bool | None = Field(
        default=None,
        description="Start simulated motors on virtual buses (default: yes when the bus's "
        "interface is virtual).",
    )
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)
    models: dict[str, ModelSpec] = Field(
        default_factory=dict, description="New models, or presets with other figures."
    )
    motors: list[MotorSpec] = Field(min_length=1, description="One entry per joint.")

    @field_validator("interface")
    @classmethod
    def _interface(cls, name: str) -> str:
        return _check_interface(name)

    @field_validator("models")
    @classmethod
    def _models(cls, models: dict[str, ModelSpec]) -> dict[str, ModelSpec]:
        for name, spec in models.items():
            spec.build(name)  # raises ValueError naming what is missing
        return models

    # ------------------------------------------------------------------ building
    def resolved_models(self) -> dict[str, MotorModel]:
        """The robot file's own models."""
        return {n: s.build(n) for n, s in self.models.items()}

    def bus_settings(self, bus: str) -> tuple[str, int, dict[str, Any]]:
        """(interface, bitrate, options) of one bus."""
        ch = self.channels.get(bus) or ChannelSpec()
        return ch.interface or self.interface, ch.bitrate or self.bitrate, dict(ch.options)

    def simulated(self, bus: str) -> bool:
        """Whether ``bus`` is served by simulated motors."""
        interface = self.bus_settings(bus)[0]
        return interface == "virtual" and self.simulate is not False

    def buses(self) -> list[str]:
        """Bus names in the order motors first name them."""
        return list(dict.fromkeys(m.bus for m in self.motors))

    def resolve(self, joints: Sequence[JointLimits]) -> tuple[list[Motor], list[tuple[str, str]]]:
        """Motors in robot joint order, and (key, message) problems against ``joints``.

        Problems: unknown models, joints that are not the robot's or have no motor or two,
        ids that clash on a bus or that a reply form cannot carry, joint limits the
        motor's ranges cannot carry.
        """
        models = self.resolved_models()
        index = {j.name: i for i, j in enumerate(joints)}
        problems: list[str] = []
        motors: list[tuple[int, Motor]] = []
        first: dict[str, int] = {}
        for i, m in enumerate(self.motors):
            where = f"motors[{i}] ({m.joint})"
            if m.joint in first:
                problems.append(f"{where}: joint {m.joint} already has motors[{first[m.joint]}]")
                continue
            first[m.joint] = i
            if m.joint not in index:
                problems.append(f"{where}: {m.joint!r} is not a robot joint"
                                + did_you_mean(m.joint, list(index)))
                continue
            if resolve_model(m.model, models) is None:
                problems.append(f"{where}: unknown motor model {m.model!r}"
                                + did_you_mean(m.model, known_models(models))
                                + f" (known: {', '.join(known_models(models))})")
                continue
            motors.append((i, resolve_motor(m, index[m.joint], models)))
        driven = {m.joint for m in self.motors}
        missing = [j.name for j in joints if j.name not in driven]
        if missing:
            problems.append(f"no motor drives {', '.join(missing)}: every joint needs one entry")
        problems += _id_problems(motors)
        for _, motor in motors:
            problems += _range_problems(motor, joints[motor.index])
        resolved = sorted((motor for _, motor in motors), key=lambda motor: motor.index)
        return resolved, [("motors", p) for p in problems]

    def problems(
        self, joints: Sequence[JointLimits], base_dir: Path, update_rate: float
    ) -> list[tuple[str, str]]:
        """What ``bar validate`` reports against the robot and the control rate."""
        _, problems = self.resolve(joints)
        period_ms = 1000.0 / update_rate
        if self.reply_window_ms >= period_ms:
            problems.append(("reply_window_ms", f"reply_window_ms {self.reply_window_ms:g} does "
                             f"not fit in the control period of {period_ms:g} ms"))
        if self.reply_timeout_ms < 2 * period_ms:
            problems.append(("reply_timeout_ms", f"reply_timeout_ms {self.reply_timeout_ms:g} "
                             f"is shorter than two control periods ({2 * period_ms:g} ms): "
                             "every late reply would be a fault"))
        for bus in self.buses():
            count = sum(1 for m in self.motors if m.bus == bus)
            bitrate = self.bus_settings(bus)[1]
            frames = 2 * count * update_rate
            capacity = bitrate / BITS_PER_FRAME
            if frames > capacity:
                problems.append(("motors", f"bus {bus} carries {count} motors at {update_rate:g} "
                                 f"Hz: {frames:,.0f} frames/s (a command and a reply each), "
                                 f"more than the ~{capacity:,.0f} a {bitrate:,} bit/s bus "
                                 "carries; spread them over more buses or lower update_rate"))
        return problems

    def create(self, joints: Sequence[JointLimits], base_dir: Path) -> MitCanHardware:
        """The driver (buses are opened by ``start``)."""
        from bar.hardware.mit.driver import MitCanHardware

        return MitCanHardware(self, joints)


def _id_problems(motors: list[tuple[int, Motor]]) -> list[str]:
    """Ids that clash on one bus, ids a reply form cannot carry."""
    out: list[str] = []
    by_cmd: dict[tuple[str, int], int] = {}
    by_reply: dict[tuple[str, int, int], int] = {}
    for i, m in motors:
        where = f"motors[{i}] ({m.joint})"
        if m.model.reply_format is not ReplyFormat.DAMIAO and m.can_id > 0xFF:
            out.append(f"{where}: can_id 0x{m.can_id:X} does not fit in byte 0 of a "
                       f"{m.model.reply_format.value} reply (at most 0xFF)")
        key = (m.bus, m.can_id)
        if key in by_cmd:
            out.append(f"{where}: can_id 0x{m.can_id:02X} on {m.bus} is already "
                       f"motors[{by_cmd[key]}]'s")
        by_cmd.setdefault(key, i)
        for arb, byte0 in m.reply_keys():
            rkey = (m.bus, arb, byte0)
            other = by_reply.get(rkey)
            if other is not None and other != i:
                out.append(f"{where}: its replies (id 0x{arb:02X}, byte 0 0x{byte0:02X}) cannot "
                           f"be told from motors[{other}]'s on {m.bus}; give it another "
                           "reply_id")
                break
            by_reply[rkey] = i
    for i, m in motors:
        other = by_cmd.get((m.bus, m.reply_id))
        if other is not None:
            out.append(f"motors[{i}] ({m.joint}): reply_id 0x{m.reply_id:02X} is the can_id of "
                       f"motors[{other}] on {m.bus}: replies would read as commands")
    return out


def _range_problems(m: Motor, j: JointLimits) -> list[str]:
    """Joint limits the motor's ranges cannot carry (the codec would clamp silently)."""
    out: list[str] = []
    g, mm = m.gear_ratio, m.model
    ends = sorted(m.direction * g * q + m.zero_offset for q in (j.position_min, j.position_max))
    if ends[0] < -mm.position_max or ends[1] > mm.position_max:
        out.append(f"{m.label}: joint limits [{j.position_min:g}, {j.position_max:g}] rad are "
                   f"motor positions [{ends[0]:.3g}, {ends[1]:.3g}], outside ±{mm.position_max:g}")
    checks = (
        ("velocity_limit", j.velocity_max, g, mm.velocity_max, "velocity_max", "rad/s"),
        ("effort_limit", j.effort_max, 1.0 / g, mm.torque_max, "torque_max", "N m"),
        ("stiffness_limit", j.stiffness_max, 1.0 / (g * g), mm.kp_max, "kp_max", "N m/rad"),
        ("damping_limit", j.damping_max, 1.0 / (g * g), mm.kd_max, "kd_max", "N m s/rad"),
    )
    for what, joint_value, factor, motor_max, field, unit in checks:
        motor_value = joint_value * factor
        if motor_value > motor_max * (1 + 1e-9):
            out.append(f"{m.label}: the joint's {what} {joint_value:g} is {motor_value:.4g} {unit} "
                       f"at the motor, above {mm.name}'s {field} {motor_max:g}; lower the joint "
                       "limit or set the motor's range")
    return out
