"""``mujoco`` hardware: the robot simulated in MuJoCo, in lockstep with the control loop.

Each control tick, ``write`` loads the MIT command into the model's bar actuators (see
:mod:`bar.hardware.mujoco_model`) and ``step`` advances a whole number of physics steps
in one ``mj_step`` call, so MuJoCo applies the MIT law at every physics step with that
step's q and dq, clamped to the effort limits. ``read`` returns joint positions,
velocities, the applied torques and the IMU (orientation, gyro, accelerometer sensors on
the IMU site; when the model has none, the base body's orientation relative to the one it
had at start, and its free joint's angular velocity).

The initial state is the model's ``keyframe`` (or its reference pose), with every robot
joint clamped inside its range (MuJoCo would otherwise push it back violently on the first
step). A floating base is watched (:mod:`bar.hardware.mujoco_base`): its height, tilt and
displacement go in the run summary, and a ``support`` holds it until released.

A simulation that goes unstable (a non-finite state, or MuJoCo's bad-acceleration reset)
is never hidden: from then on ``read`` reports NaN, which the safety monitor turns into a
fault, and ``diverged`` says what happened and when. A floating base in free fall (no
floor) ends the run the same way, with its own message.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Literal, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.control.limits import JointLimits
from bar.errors import HardwareError
from bar.fast_numpy import copyto, count_nonzero
from bar.hardware.base import HardwareState
from bar.hardware.mujoco_base import BaseWatch
from bar.hardware.mujoco_gather import Gather, gatherer
from bar.hardware.mujoco_imu import find_imu, level_mount
from bar.hardware.mujoco_model import ModelError, load_model
from bar.hardware.piano_sensor import KeyboardSensor

log = logging.getLogger(__name__)

INSTABILITY_WARNINGS = tuple(
    int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                     mujoco.mjtWarning.mjWARN_BADQACC)
)
"""MuJoCo resets the simulation when it sees these; for bar they mean it went unstable."""
FULL_CHECK_EVERY = 10
"""Ticks between the whole-model finite check of qvel (MuJoCo's own checks run every step)."""


class MujocoSettings(Protocol):
    """What the simulation reads from its configuration.

    :class:`~bar.hardware.mujoco_spec.MujocoHardwareSpec` provides it; naming only this
    protocol lets the spec build the simulation without the two importing each other.
    """

    base: Literal["fixed", "floating"]
    base_body: str | None
    timestep: float | None
    keyframe: str | None
    integrator: Literal["Euler", "implicit", "implicitfast", "RK4"] | None
    fall_height_fraction: float
    imu_orientation_sensor: str | None
    imu_gyro_sensor: str | None
    imu_accelerometer_sensor: str | None

    @property
    def holds_base(self) -> bool:
        """Whether a support holds the floating base until released."""
        ...

    def model_path(self, base_dir: Path) -> Path:
        """The MJCF file."""
        ...


def substeps_for(period: float, timestep: float) -> int:
    """How many physics steps make one control period; refuse if not a whole number."""
    n = period / timestep
    whole = round(n)
    if whole < 1 or abs(n - whole) > 1e-6 * max(1.0, n):
        raise HardwareError(
            f"the control period {period * 1000:g} ms is not a whole number of physics steps "
            f"of {timestep * 1000:g} ms ({n:.4g}); change controller_manager.update_rate or "
            "hardware.timestep so that they fit"
        )
    return whole


class MujocoHardware:
    """A MuJoCo simulation behind the :class:`~bar.hardware.SimulatedHardware` protocol."""

    def __init__(
        self, spec: MujocoSettings, joints: Sequence[JointLimits], base_dir: Path
    ) -> None:
        self.spec = spec
        self.path = spec.model_path(base_dir)
        loaded = load_model(self.path, joints, spec.base, spec.base_body, spec.timestep,
                            support=spec.holds_base, integrator=spec.integrator)
        self.model = loaded.model
        self.data = mujoco.MjData(self.model)
        self.floating = loaded.floating
        self.base_body = loaded.base_body
        self._qpos_index = loaded.qpos_index
        self._dof_index = loaded.dof_index
        self.joint_names: Sequence[str] = tuple(j.name for j in joints)
        if spec.keyframe is not None:
            try:
                key = self.model.key(spec.keyframe).id
            except KeyError:
                known = [self.model.key(k).name for k in range(self.model.nkey)]
                raise ModelError(f"keyframe {spec.keyframe!r} is not in {self.path}; its "
                                 f"keyframes: {known}") from None
            mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        self.clamped = self._clamp_into_ranges()
        mujoco.mj_forward(self.model, self.data)
        n = len(joints)
        self._bias_kp = self.model.actuator_biasprm[:, 1]
        self._bias_kd = self.model.actuator_biasprm[:, 2]
        self._ctrl = self.data.ctrl
        self._scratch = np.zeros(n)
        self._write_bound: NDArray[np.float64] | None = None
        self._write_views: tuple[NDArray[np.float64], ...] = ()
        # The command last loaded into the actuators: MuJoCo keeps actuator parameters
        # between steps, so an unchanged command (a held pose, a policy between its steps)
        # needs no new load. NaN never equals itself, so a non-finite command always loads.
        self._written = np.full((n, 5), np.nan)
        self._write_changed = np.zeros((n, 5), dtype=bool)
        self._nstep = 0
        self._period = 0.0
        self.time = 0.0
        self._unstable = ""
        self._instability = tuple(self.data.warning[w] for w in INSTABILITY_WARNINGS)
        self._instability_seen = self._instability_count()
        self._qvel = self.data.qvel
        self._steps = 0
        self._body_id = self.model.body(self.base_body).id
        self.imu = find_imu(self.model, self._body_id, spec.imu_orientation_sensor,
                            spec.imu_gyro_sensor, spec.imu_accelerometer_sensor)
        self._quat_index, self._gyro_index, self._acc_index = (
            None if sensor is None else np.arange(sensor.adr, sensor.adr + sensor.dim)
            for sensor in (self.imu.orientation, self.imu.gyro, self.imu.accelerometer)
        )
        self._imu_mount = np.array([1.0, 0.0, 0.0, 0.0])
        if self._quat_index is not None:
            self._imu_mount = level_mount(self.data.sensordata[self._quat_index])
        # Without IMU sensors the base body's pose stands in, relative to its pose at start:
        # many models' root frames are not z-up (dm_control's CMU humanoid lies on its side).
        self._base_inverse = np.zeros(4)
        mujoco.mju_negQuat(self._base_inverse, self.data.xquat[self._body_id])
        self.base: BaseWatch | None = None
        if self.floating:
            self.base = BaseWatch(self.model, self.data, self._body_id, loaded.support_id,
                                  spec.fall_height_fraction)
            self.base.start()
        self.viewer: object | None = None
        # Key joints (key_<note>) of a simulated piano: not robot joints, read as key states.
        self.keyboard = KeyboardSensor.find(self.model, self.data)
        self.state, self._gather, self._gathered, self._quat_args = self._read_plan(n)

    def _read_plan(self, n: int) -> tuple[
        HardwareState, Gather, NDArray[np.float64],
        tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    ]:
        """What ``read`` copies, as one gather into one vector the state's arrays view.

        The vector is q, dq, tau (the state's ``stacked`` rows), the raw orientation (the
        IMU's framequat, else the base body's xquat), then the gyro and the accelerometer
        when there are values for them.
        """
        fields: list[tuple[str, NDArray[np.intp]]] = [
            ("qpos", self._qpos_index), ("qvel", self._dof_index),
            ("actuator_force", np.arange(n)),
        ]
        if self._quat_index is not None:
            fields.append(("sensordata", self._quat_index))
        else:
            fields.append(("xquat", self._body_id * 4 + np.arange(4)))
        gyro: tuple[str, NDArray[np.intp]] | None = None
        if self._gyro_index is not None:
            gyro = ("sensordata", self._gyro_index)
        elif self.floating:
            gyro = ("qvel", np.arange(3, 6))
        if gyro is not None:
            fields.append(gyro)
        if self._acc_index is not None:
            fields.append(("sensordata", self._acc_index))
        size = sum(len(index) for _, index in fields)
        gathered = np.zeros(size)
        stacked = gathered[:3 * n].reshape(3, n)
        raw = gathered[3 * n:3 * n + 4]
        state = HardwareState(
            position=stacked[0], velocity=stacked[1], effort=stacked[2],
            # No per-joint time: every joint is read from the simulation every tick, so
            # none can be stale (the safety monitor then skips the age check).
            last_update=np.zeros(0), motor_fault=np.zeros(n, dtype=bool),
            motor_fault_message=[""] * n, stacked=stacked,
        )
        end = 3 * n + 4
        if gyro is not None:
            state.imu_angular_velocity = gathered[end:end + 3]
            end += 3
        if self._acc_index is not None:
            state.imu_linear_acceleration = gathered[end:end + 3]
        # reported orientation = framequat ⊗ mount, or base⁻¹(start) ⊗ xquat without a sensor;
        # a level IMU (mount = identity) is read straight into the state: nothing to turn.
        quat_args: tuple[NDArray[np.float64], NDArray[np.float64]] | None = (
            (raw, self._imu_mount) if self._quat_index is not None
            else (self._base_inverse, raw))
        if self._quat_index is not None and np.array_equal(self._imu_mount, [1.0, 0, 0, 0]):
            state.imu_orientation = raw
            quat_args = None
        return state, gatherer(self.data, fields), gathered, quat_args

    def _clamp_into_ranges(self) -> list[str]:
        """Put every limited robot joint inside its range; the ones moved, for the log."""
        m, qpos = self.model, self.data.qpos
        moved: list[str] = []
        for name, adr in zip(self.joint_names, self._qpos_index, strict=True):
            j = m.joint(name).id
            if not m.jnt_limited[j]:
                continue
            lo, hi = (float(x) for x in m.jnt_range[j])
            q = float(qpos[adr])
            if not lo <= q <= hi:
                qpos[adr] = min(max(q, lo), hi)
                moved.append(f"{name} {q:.3g} → {qpos[adr]:.3g}")
        if moved:
            log.warning("%s: %d joint(s) started outside their range and were clamped into "
                        "it: %s", self.path.name, len(moved), ", ".join(moved))
        return moved

    @property
    def diverged(self) -> str:
        """Why the simulation cannot go on (unstable, a free fall, a fall nobody expected),
        or ``""``."""
        if self._unstable:
            return self._unstable
        return self.base.unexpected_fall if self.base is not None else ""

    def release_support(self, t: float, by: str) -> str:
        """Let go of the floating base's support (once); what happened."""
        if self.base is None:
            return "no support to release: the base is fixed"
        return self.base.release(t, by)

    def expect_fall(self, t: float) -> str:
        """From ``t`` on a fall of the floating base is expected (script ``T:expect_fall``)."""
        if self.base is None:
            return "nothing can fall: the base is fixed"
        return self.base.expect_fall(t)

    def base_summary(self) -> dict[str, object] | None:
        """The run summary's ``base`` object (floating bases only)."""
        return self.base.summary() if self.base is not None else None

    def _instability_count(self) -> int:
        a, b, c = self._instability
        return int(a.number + b.number + c.number)

    @property
    def timestep(self) -> float:
        """Physics step, s."""
        return float(self.model.opt.timestep)

    def substeps(self, period: float) -> int:
        """Physics steps per control period (raises if it is not a whole number)."""
        return substeps_for(period, self.timestep)

    def start(self) -> None:
        """Nothing to open: the model is compiled."""

    def read(self, time: float) -> None:
        """Joint state, applied torques and IMU into ``state`` (one gather, one quaternion)."""
        s = self.state
        if self._unstable:
            s.position.fill(math.nan)
            s.velocity.fill(math.nan)
            return
        self._gather(self._gathered)
        turn = self._quat_args
        if turn is not None:
            mujoco.mju_mulQuat(s.imu_orientation, turn[0], turn[1])

    def write(self, commands: NDArray[np.float64], time: float) -> None:
        """Load the MIT command into the actuators: ctrl = kp q* + kd dq* + tau_ff.

        A command equal, value for value, to the one loaded last is not loaded again (two
        calls instead of eight); anything that changes the actuators otherwise forgets the
        last load (:meth:`_forget_write`).
        """
        if commands is not self._write_bound:
            self._bind_write(commands)
        changed = self._write_changed
        np.not_equal(commands, self._written, out=changed)
        if not count_nonzero(changed):
            return
        copyto(self._written, commands)
        kp, kd, q, dq, tau = self._write_views
        ctrl, scratch = self._ctrl, self._scratch
        # One-dimensional column views: numpy runs each in one inner loop, where an (n, 2)
        # strided pair would cost one inner loop per joint.
        np.negative(kp, out=self._bias_kp)
        np.negative(kd, out=self._bias_kd)
        np.multiply(kp, q, out=ctrl)
        np.multiply(kd, dq, out=scratch)
        np.add(ctrl, scratch, out=ctrl)
        np.add(ctrl, tau, out=ctrl)

    def _forget_write(self) -> None:
        """The actuators were changed outside ``write``: the next write loads in full."""
        self._written.fill(math.nan)

    def _bind_write(self, commands: NDArray[np.float64]) -> None:
        """Column views of a command table, made once per table (no slicing per tick)."""
        if commands.shape != self._written.shape:
            raise HardwareError(f"a command table of shape {commands.shape} for "
                                f"{len(self.joint_names)} joints; expected "
                                f"{self._written.shape}")
        self._forget_write()
        self._write_bound = commands
        self._write_views = (commands[:, STIFFNESS], commands[:, DAMPING], commands[:, POSITION],
                             commands[:, VELOCITY], commands[:, EFFORT])

    def step(self, period: float) -> None:
        """Advance ``period`` seconds: a whole number of physics steps.

        Instability is caught here every tick: MuJoCo checks qpos, qvel (non-finite or past
        1e10) and qacc at every physics step, resets the simulation and counts a warning;
        the three counters are read after every call (three attribute reads). The sum of
        every qvel (a reduction over the whole model) is only a second opinion after
        MuJoCo's own checks, so it runs every ``FULL_CHECK_EVERY`` ticks; see
        docs/performance.md for why that loses nothing.
        """
        if period != self._period:
            self._nstep = self.substeps(period)
            self._period = period
        if self._unstable:
            return
        mujoco.mj_step(self.model, self.data, self._nstep)  # positional: pybind kwargs are slow
        self.time += period
        self._steps += 1
        a, b, c = self._instability
        bad = a.number + b.number + c.number
        if bad != self._instability_seen or (
            not self._steps % FULL_CHECK_EVERY
            and not math.isfinite(float(np.add.reduce(self._qvel)))
        ):
            self._instability_seen = bad
            self._forget_write()  # MuJoCo's reset zeroed ctrl
            self._unstable = (
                f"the simulation became unstable at t = {self.time:.3f} s "
                "(non-finite or huge state: MuJoCo reset it)"
            )
        elif self.base is not None:
            self.base.update(self.time)

    def stop(self) -> None:
        """Zero the actuators; close the viewer if one is open."""
        self.data.ctrl[:] = 0.0
        self._bias_kp[:] = 0.0
        self._bias_kd[:] = 0.0
        self._forget_write()
        close = getattr(self.viewer, "close", None)
        if close is not None:
            close()
        self.viewer = None
