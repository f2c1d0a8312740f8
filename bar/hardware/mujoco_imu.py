"""The IMU of a MuJoCo model: its own sensors, found by type, as Menagerie models declare them.

An IMU in MJCF is a site with a ``framequat`` (orientation in the world), a ``gyro``
(angular velocity in the site's frame) and an ``accelerometer`` on it. Each of the three is
taken from the model when it has one: the sensor named in the robot file
(``hardware.imu_orientation_sensor`` etc.), else the first of that type on a site of the
base body, else the first of that type on any site. A named sensor that is missing, or of
another type, is an error naming the model's sensors. What the model lacks is stood in for
by :class:`~bar.hardware.mujoco.MujocoHardware`: the base body's orientation relative to its
start, the free joint's angular velocity, no acceleration. The orientation is levelled at
start (:func:`level_mount`): an IMU site mounted tilted on the upright robot reads upright.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from bar.hardware.mujoco_model import ModelError


@dataclass(frozen=True)
class Sensor:
    """One sensor's name and where its values are in ``sensordata``."""

    name: str
    adr: int
    dim: int


@dataclass(frozen=True)
class Imu:
    """The model's sensors bar reads as the IMU; ``None`` where the model has none."""

    orientation: Sensor | None
    gyro: Sensor | None
    accelerometer: Sensor | None

    def describe(self) -> str:
        """One line for ``bar init``: which sensors, or what stands in for them."""
        parts = [
            f"orientation {self.orientation.name!r}" if self.orientation
            else "orientation: the base body's, relative to its start (no framequat)",
            f"gyro {self.gyro.name!r}" if self.gyro
            else "gyro: the free joint's angular velocity (no gyro)",
            f"accelerometer {self.accelerometer.name!r}" if self.accelerometer
            else "no accelerometer",
        ]
        return ", ".join(parts)


KINDS = {
    "orientation": (mujoco.mjtSensor.mjSENS_FRAMEQUAT, 4, "framequat"),
    "gyro": (mujoco.mjtSensor.mjSENS_GYRO, 3, "gyro"),
    "accelerometer": (mujoco.mjtSensor.mjSENS_ACCELEROMETER, 3, "accelerometer"),
}


def _site_body(model: mujoco.MjModel, s: int) -> int | None:
    if int(model.sensor_objtype[s]) != int(mujoco.mjtObj.mjOBJ_SITE):
        return None
    return int(model.site_bodyid[int(model.sensor_objid[s])])


def _sensor(model: mujoco.MjModel, s: int) -> Sensor:
    return Sensor(model.sensor(s).name, int(model.sensor_adr[s]), int(model.sensor_dim[s]))


def _find(model: mujoco.MjModel, base_body: int, kind: str, named: str | None) -> Sensor | None:
    mj_type, dim, label = KINDS[kind]
    if named is not None:
        try:
            s = int(model.sensor(named).id)
        except KeyError:
            known = [model.sensor(i).name for i in range(model.nsensor)]
            raise ModelError(f"IMU {kind} sensor {named!r} is not in the model; its sensors: "
                             f"{known or 'none'}") from None
        if int(model.sensor_type[s]) != int(mj_type) or int(model.sensor_dim[s]) != dim:
            raise ModelError(f"IMU {kind} sensor {named!r} is not a {label} sensor")
        return _sensor(model, s)
    on_sites = [s for s in range(model.nsensor)
                if int(model.sensor_type[s]) == int(mj_type) and _site_body(model, s) is not None]
    on_base = [s for s in on_sites if _site_body(model, s) == base_body]
    chosen = (on_base or on_sites)[:1]
    return _sensor(model, chosen[0]) if chosen else None


def find_imu(model: mujoco.MjModel, base_body: int, orientation: str | None = None,
             gyro: str | None = None, accelerometer: str | None = None) -> Imu:
    """The model's IMU sensors (see the module docstring for the choice)."""
    return Imu(_find(model, base_body, "orientation", orientation),
               _find(model, base_body, "gyro", gyro),
               _find(model, base_body, "accelerometer", accelerometer))




def level_mount(start: np.ndarray) -> np.ndarray:
    """The mounting correction that levels an IMU whose orientation at start is ``start``.

    Not every model's IMU site is z-up on the standing robot (Apptronik Apollo's lies on its
    side: its framequat reads 1.57 rad of tilt on the upright robot). A real robot's IMU
    driver removes its mounting rotation; here the robot is taken to start upright (its
    standing keyframe, held by the support) and the site's tilt at start is removed, keeping
    its heading: reported = framequat ⊗ M with M = start⁻¹ ⊗ T ⊗ start, T the smallest world
    rotation taking the site's z axis at start onto the world's. M is fixed in the sensor's
    frame, so it turns with the robot.
    """
    z = np.zeros(3)
    mujoco.mju_rotVecQuat(z, np.array([0.0, 0.0, 1.0]), start)
    axis = np.cross(z, [0.0, 0.0, 1.0])
    s, c = float(np.linalg.norm(axis)), float(z[2])
    level = np.array([1.0, 0.0, 0.0, 0.0])
    if s > 1e-12:
        mujoco.mju_axisAngle2Quat(level, axis / s, math.atan2(s, c))
    elif c < 0:  # upside down: any horizontal axis
        level[:] = [0.0, 1.0, 0.0, 0.0]
    inverse, tmp, mount = np.zeros(4), np.zeros(4), np.zeros(4)
    mujoco.mju_negQuat(inverse, start)
    mujoco.mju_mulQuat(tmp, level, start)
    mujoco.mju_mulQuat(mount, inverse, tmp)
    return mount


__all__ = ["Imu", "Sensor", "find_imu", "level_mount"]
