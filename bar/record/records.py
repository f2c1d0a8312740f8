"""The fixed-layout records the control thread puts in the recording's ring.

Each ring slot (:mod:`bar.record.ring`) is a row of float64::

    [kind, topic, log t, header stamp, aux, payload ...]

=========  ===============================  =====================================
kind       payload                          aux
=========  ===============================  =====================================
JOINTS     position, velocity, effort (n)   names id (sent once on the pipe)
IMU        orientation (4), angular         1: also /tf of the IMU frame
           velocity (3), acceleration (3)
COMMAND    the command table (n x 5, rows   joints n
           position, velocity, effort,
           stiffness, damping per joint)
BODIES     xpos (nbody x 3), xquat (x 4)    bodies nbody
=========  ===============================  =====================================

``topic`` is an index into :attr:`Layout.topics`, times are stack seconds. The writer turns
a row back into the bar message it came from (:meth:`Layout.decode`) and encodes that.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bar.msgs import Header, Imu, JointState, MITCommand

JOINTS, IMU_KIND, COMMAND, BODIES = 1, 2, 3, 4
HEAD = 5
"""Numbers before the payload."""
IMU_NUMBERS = 10


class Layout:
    """The ring's row width and topic codes for one robot: ``joints`` joints, ``bodies``
    MuJoCo bodies (0 on hardware)."""

    def __init__(self, topics: tuple[str, ...], joints: int, bodies: int) -> None:
        self.topics = topics
        self.code = {t: float(i) for i, t in enumerate(topics)}
        self.payload = max(5 * joints, 7 * bodies, IMU_NUMBERS)
        self.width = HEAD + self.payload

    def decode(self, row: np.ndarray, names: dict[int, list[str]],
               joint_names: list[str]) -> tuple[int, str, float, Any, int]:
        """(kind, topic, log t, the message, aux) of a row; for BODIES the message is
        (xpos, xquat), views of the row. Raises KeyError for a names id not known yet."""
        kind, topic, t, stamp, aux = (int(row[0]), self.topics[int(row[1])], float(row[2]),
                                      float(row[3]), int(row[4]))
        p = row[HEAD:]
        if kind == JOINTS:
            label = names[aux]
            n = len(label)
            return kind, topic, t, JointState(Header(stamp), label, p[:n].copy(),
                                              p[n:2 * n].copy(), p[2 * n:3 * n].copy()), aux
        if kind == IMU_KIND:
            return kind, topic, t, Imu(Header(stamp), p[0:4].copy(), p[4:7].copy(),
                                       p[7:10].copy()), aux
        if kind == COMMAND:
            c = p[:5 * aux].reshape(aux, 5)
            return kind, topic, t, MITCommand(Header(stamp), joint_names, c[:, 0].copy(),
                                              c[:, 1].copy(), c[:, 2].copy(), c[:, 3].copy(),
                                              c[:, 4].copy()), aux
        if kind == BODIES:
            return kind, topic, t, (p[:3 * aux].reshape(aux, 3),
                                    p[3 * aux:7 * aux].reshape(aux, 4)), aux
        raise ValueError(f"a recording ring row of unknown kind {kind}")
