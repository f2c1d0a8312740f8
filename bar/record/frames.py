"""MuJoCo bodies as tf frames: each body's pose in its parent body (tf2_msgs/TFMessage).

Frames are MuJoCo body names; body 0 is ``world``, the root (an unnamed body is
``body_<id>``). A body with a joint moves relative to its parent and goes on ``/tf``; one
without (welded to its parent) never does, and goes once on ``/tf_static``. Poses are
taken from ``data.xpos``/``data.xquat`` (world frame, as MuJoCo computed them for the last
step) and expressed in the parent: ``p = R_parentᵀ (x_body - x_parent)``,
``q = q_parent⁻¹ q_body``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bar.record.ros2_types import ros_stamp


def body_names(model: Any) -> list[str]:
    """Every body's frame name, by body id."""
    import mujoco

    return ["world", *(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body_{b}"
                       for b in range(1, model.nbody))]


class BodyFrames:
    """The tf frames of one MuJoCo model; :meth:`snapshot` in the control thread, then
    :meth:`transforms` anywhere."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self.names = body_names(model)
        self.parents = [int(p) for p in model.body_parentid]
        bodies = range(1, model.nbody)
        self.moving = [b for b in bodies if model.body_jntnum[b]]
        self.fixed = [b for b in bodies if not model.body_jntnum[b]]

    @staticmethod
    def snapshot(data: Any) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the world poses (xpos, xquat): cheap, and safe to read later."""
        return data.xpos.copy(), data.xquat.copy()

    def transforms(self, poses: tuple[np.ndarray, np.ndarray], bodies: list[int],
                   ns: int) -> dict[str, Any]:
        """A tf2_msgs/TFMessage dict: ``bodies`` in their parents, stamped ``ns``.

        Computed for all ``bodies`` at once (numpy over arrays, not per body): this runs at
        the recording's rate.
        """
        xpos, xquat = poses
        child = np.asarray(bodies, dtype=int)
        parent = np.asarray([self.parents[b] for b in bodies], dtype=int)
        qp = xquat[parent]
        w, x, y, z = qp.T
        # R_parentᵀ (x_body - x_parent), with R from the parent's unit quaternion.
        rot = np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ], -2)
        translation = np.einsum("nji,nj->ni", rot, xpos[child] - xpos[parent]).tolist()
        rotation = _quat_mul(qp * np.array([1.0, -1.0, -1.0, -1.0]), xquat[child]).tolist()
        stamp = ros_stamp(ns)
        return {"transforms": [
            {"header": {"stamp": stamp, "frame_id": self.names[p]},
             "child_frame_id": self.names[b],
             "transform": {"translation": {"x": tx, "y": ty, "z": tz},
                           "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}
            for b, p, (tx, ty, tz), (qw, qx, qy, qz)
            in zip(bodies, parent.tolist(), translation, rotation, strict=True)]}


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton products of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
                    -1)
