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

from bar.record.ros2_types import tf_message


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
        self._index: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def _indices(self, bodies: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """(bodies, their parents) as index arrays, made once per list of bodies."""
        key = tuple(bodies)
        found = self._index.get(key)
        if found is None:
            found = self._index[key] = (np.asarray(bodies, dtype=int),
                                        np.asarray([self.parents[b] for b in bodies],
                                                   dtype=int))
        return found

    @staticmethod
    def snapshot(data: Any) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the world poses (xpos, xquat): cheap, and safe to read later."""
        return data.xpos.copy(), data.xquat.copy()

    def pairs(self, bodies: list[int]) -> list[tuple[str, str]]:
        """(parent frame, child frame) of each of ``bodies``."""
        return [(self.names[self.parents[b]], self.names[b]) for b in bodies]

    def relative(self, poses: tuple[np.ndarray, np.ndarray],
                 bodies: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """(translation n × 3, rotation n × 4 as w x y z) of ``bodies`` in their parents.

        Both are sums of products, computed as matrix products over the outer products of
        their factors: a handful of numpy calls for all bodies at once, not dozens (this
        runs at the recording's rate).
        """
        xpos, xquat = poses
        child, parent = self._indices(bodies)
        n = len(child)
        qp, qc, d = xquat[parent], xquat[child], xpos[child] - xpos[parent]
        qq = (qp[:, :, None] * qp[:, None, :]).reshape(n, 16, 1)
        translation = d + (qq * d[:, None, :]).reshape(n, 48) @ _ROTATE_BACK
        rotation = (qp[:, :, None] * qc[:, None, :]).reshape(n, 16) @ _CONJUGATE_TIMES
        return translation, rotation

    def transforms(self, poses: tuple[np.ndarray, np.ndarray], bodies: list[int],
                   ns: int) -> dict[str, Any]:
        """A tf2_msgs/TFMessage dict: ``bodies`` in their parents, stamped ``ns``."""
        return tf_message(self.pairs(bodies), ns, *self.relative(poses, bodies))


def _tensor(shape: tuple[int, ...], terms: str) -> np.ndarray:
    """A coefficient array from terms ``"+2 x y dy tx"`` (coefficient, then the factors'
    names, the output's last): quaternion components w x y z, vector components dx dy dz,
    outputs tx ty tz (a vector) or rw rx ry rz (a quaternion)."""
    index = {"w": 0, "x": 1, "y": 2, "z": 3, "dx": 0, "dy": 1, "dz": 2, "tx": 0, "ty": 1,
             "tz": 2, "rw": 0, "rx": 1, "ry": 2, "rz": 3, "bw": 0, "bx": 1, "by": 2, "bz": 3}
    out = np.zeros(shape)
    for term in terms.split(","):
        coefficient, *names = term.split()
        out[tuple(index[n] for n in names)] += float(coefficient)
    return out.reshape(-1, shape[-1])


_ROTATE_BACK = _tensor((4, 4, 3, 3), (
    "-2 y y dx tx, -2 z z dx tx, 2 x y dy tx, 2 z w dy tx, 2 x z dz tx, -2 y w dz tx,"
    "2 x y dx ty, -2 z w dx ty, -2 x x dy ty, -2 z z dy ty, 2 y z dz ty, 2 x w dz ty,"
    "2 x z dx tz, 2 y w dx tz, 2 y z dy tz, -2 x w dy tz, -2 x x dz tz, -2 y y dz tz"))
"""R(q)ᵀ d − d as a linear map of the products q_j q_k d_l (R from a unit quaternion q)."""
_CONJUGATE_TIMES = _tensor((4, 4, 4), (
    "1 w bw rw, 1 x bx rw, 1 y by rw, 1 z bz rw,"
    "1 w bx rx, -1 x bw rx, -1 y bz rx, 1 z by rx,"
    "1 w by ry, 1 x bz ry, -1 y bw ry, -1 z bx ry,"
    "1 w bz rz, -1 x by rz, 1 y bx rz, -1 z bw rz"))
"""The Hamilton product q⁻¹ b (q a unit quaternion) as a linear map of the products q_i b_j."""
