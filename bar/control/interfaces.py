"""Command and state interfaces: names, the per-joint table, and loans to controllers.

Every joint has five command interfaces (the MIT law's inputs) and three state interfaces.
They live in two contiguous arrays, joints × interfaces, owned by the controller manager.
A controller sees only what it claimed, through a *loan*: a view of the table when its
joints are a contiguous run in robot order (the usual case), otherwise a private buffer
that the manager copies in before and out after ``update()``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

COMMAND_INTERFACES: tuple[str, ...] = ("position", "velocity", "effort", "stiffness", "damping")
STATE_INTERFACES: tuple[str, ...] = ("position", "velocity", "effort")

# Column indices into command arrays (and, for the first three, state arrays).
POSITION, VELOCITY, EFFORT, STIFFNESS, DAMPING = range(5)


def interface_name(joint: str, interface: str) -> str:
    """``<joint>/<interface>``, ros2_control's naming."""
    return f"{joint}/{interface}"


def split_interface_name(name: str) -> tuple[str, str]:
    """The joint and interface of ``<joint>/<interface>`` (joint names may hold '/')."""
    joint, sep, interface = name.rpartition("/")
    if not sep or not joint or not interface:
        raise ValueError(f"interface name {name!r} is not of the form <joint>/<interface>")
    return joint, interface


def all_command_interfaces(joints: Sequence[str]) -> list[str]:
    """All five command interfaces of each joint, joint-major."""
    return [interface_name(j, i) for j in joints for i in COMMAND_INTERFACES]


def all_state_interfaces(joints: Sequence[str]) -> list[str]:
    """All three state interfaces of each joint, joint-major."""
    return [interface_name(j, i) for j in joints for i in STATE_INTERFACES]


@dataclass(frozen=True, slots=True)
class Claim:
    """Which cells of the table a controller holds: its rows in its own order, and a mask."""

    rows: NDArray[np.intp]
    """Robot joint index of each of the controller's rows."""
    mask: NDArray[np.bool_]
    """(len(rows), n_interfaces): True where the controller claimed the interface."""
    names: tuple[str, ...]
    """The claimed interface names, as the controller asked for them."""

    def table_mask(self, n_joints: int) -> NDArray[np.bool_]:
        """The claim as a mask over the whole table (n_joints × n_interfaces)."""
        full = np.zeros((n_joints, self.mask.shape[1]), dtype=bool)
        full[self.rows] |= self.mask
        return full


def make_claim(
    names: Sequence[str], joint_index: dict[str, int], interfaces: Sequence[str]
) -> Claim:
    """Resolve interface names to a :class:`Claim`; raise ValueError naming what is unknown."""
    rows: list[int] = []
    row_of: dict[int, int] = {}
    cells: list[tuple[int, int]] = []
    for name in names:
        joint, interface = split_interface_name(name)
        if joint not in joint_index:
            raise ValueError(f"{name}: joint {joint!r} is not a joint of the robot")
        if interface not in interfaces:
            raise ValueError(f"{name}: unknown interface {interface!r}; known: {list(interfaces)}")
        j = joint_index[joint]
        if j not in row_of:
            row_of[j] = len(rows)
            rows.append(j)
        cells.append((row_of[j], interfaces.index(interface)))
    mask = np.zeros((len(rows), len(interfaces)), dtype=bool)
    for r, c in cells:
        mask[r, c] = True
    return Claim(np.asarray(rows, dtype=np.intp), mask, tuple(names))


class Loan:
    """A controller's window on one table: ``array`` has one row per claimed joint.

    ``pull`` refreshes a private buffer from the table and ``push`` writes the claimed cells
    back; both do nothing when ``array`` is a view.
    """

    def __init__(self, table: NDArray[np.float64], claim: Claim) -> None:
        self._table = table
        self._rows = claim.rows
        self._mask = claim.mask
        n = len(claim.rows)
        start = int(claim.rows[0]) if n else 0
        contiguous = n > 0 and bool(np.array_equal(claim.rows, np.arange(start, start + n)))
        self.is_view = contiguous and bool(claim.mask.all())
        if self.is_view:
            self.array: NDArray[np.float64] = table[start : start + n]
        else:
            self.array = np.zeros((n, table.shape[1]))
            self._cells = np.nonzero(claim.mask)
            self._table_cells = (claim.rows[self._cells[0]], self._cells[1])

    def pull(self) -> None:
        """Copy the table into a private buffer (no-op for views)."""
        if not self.is_view and len(self._rows):
            np.take(self._table, self._rows, axis=0, out=self.array)

    def push(self) -> None:
        """Copy the claimed cells of a private buffer into the table (no-op for views)."""
        if not self.is_view and len(self._rows):
            self._table[self._table_cells] = self.array[self._cells]


class InterfaceTable:
    """The command (joints × 5) and state (joints × 3) arrays, in robot joint order."""

    def __init__(self, joint_names: Sequence[str]) -> None:
        if len(set(joint_names)) != len(joint_names):
            raise ValueError("joint names must be unique")
        self.joint_names: tuple[str, ...] = tuple(joint_names)
        self.joint_index: dict[str, int] = {j: i for i, j in enumerate(joint_names)}
        n = len(joint_names)
        self.commands: NDArray[np.float64] = np.zeros((n, len(COMMAND_INTERFACES)))
        self.states: NDArray[np.float64] = np.zeros((n, len(STATE_INTERFACES)))

    def command_claim(self, names: Sequence[str]) -> Claim:
        """Resolve command interface names."""
        return make_claim(names, self.joint_index, COMMAND_INTERFACES)

    def state_claim(self, names: Sequence[str]) -> Claim:
        """Resolve state interface names."""
        return make_claim(names, self.joint_index, STATE_INTERFACES)
