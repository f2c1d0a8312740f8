"""Interface names, claims, and the loans through which controllers see the tables."""

from __future__ import annotations

import numpy as np
import pytest

from bar.control import (
    COMMAND_INTERFACES,
    DAMPING,
    EFFORT,
    POSITION,
    STATE_INTERFACES,
    STIFFNESS,
    VELOCITY,
    InterfaceTable,
    all_command_interfaces,
    all_state_interfaces,
    interface_name,
)
from bar.control.interfaces import Loan, split_interface_name

JOINTS = ("j0", "j1", "j2", "j3")


@pytest.fixture
def table() -> InterfaceTable:
    t = InterfaceTable(JOINTS)
    t.commands[:] = np.arange(t.commands.size, dtype=float).reshape(t.commands.shape)
    t.states[:] = -np.arange(t.states.size, dtype=float).reshape(t.states.shape)
    return t


# ----------------------------------------------------------------------------- names


def test_interface_names_and_column_indices_follow_ros2_control_and_the_mit_law() -> None:
    assert COMMAND_INTERFACES == ("position", "velocity", "effort", "stiffness", "damping")
    assert STATE_INTERFACES == ("position", "velocity", "effort")
    assert (POSITION, VELOCITY, EFFORT, STIFFNESS, DAMPING) == (0, 1, 2, 3, 4)
    assert interface_name("knee", "effort") == "knee/effort"


def test_all_interfaces_are_joint_major() -> None:
    assert all_command_interfaces(["a", "b"])[:6] == [
        "a/position", "a/velocity", "a/effort", "a/stiffness", "a/damping", "b/position",
    ]
    assert all_state_interfaces(["a", "b"]) == [
        "a/position", "a/velocity", "a/effort", "b/position", "b/velocity", "b/effort",
    ]


def test_split_interface_name_keeps_slashes_in_the_joint_name() -> None:
    assert split_interface_name("left/knee/position") == ("left/knee", "position")


@pytest.mark.parametrize("bad", ["position", "/position", "knee/", ""])
def test_split_interface_name_refuses_names_without_joint_and_interface(bad: str) -> None:
    with pytest.raises(ValueError, match="<joint>/<interface>"):
        split_interface_name(bad)


# ---------------------------------------------------------------------------- claims


def test_table_refuses_duplicate_joint_names() -> None:
    with pytest.raises(ValueError, match="unique"):
        InterfaceTable(["a", "b", "a"])


def test_table_shapes_are_joints_by_interfaces(table: InterfaceTable) -> None:
    assert table.commands.shape == (4, 5)
    assert table.states.shape == (4, 3)
    assert table.joint_index == {"j0": 0, "j1": 1, "j2": 2, "j3": 3}


def test_claim_of_an_unknown_joint_names_the_joint(table: InterfaceTable) -> None:
    with pytest.raises(ValueError, match="'elbow' is not a joint of the robot"):
        table.command_claim(["j0/position", "elbow/position"])


def test_claim_of_an_unknown_interface_lists_the_known_ones(table: InterfaceTable) -> None:
    with pytest.raises(ValueError, match=r"unknown interface 'torque'.*stiffness"):
        table.command_claim(["j0/torque"])


def test_stiffness_is_a_command_interface_but_not_a_state_interface(
    table: InterfaceTable,
) -> None:
    assert table.command_claim(["j0/stiffness"]).mask.tolist() == [
        [False, False, False, True, False]
    ]
    with pytest.raises(ValueError, match="unknown interface 'stiffness'"):
        table.state_claim(["j0/stiffness"])


def test_claim_rows_follow_the_controllers_joint_order(table: InterfaceTable) -> None:
    claim = table.command_claim(["j2/effort", "j0/position", "j2/damping"])
    assert claim.rows.tolist() == [2, 0]
    assert claim.mask.tolist() == [
        [False, False, True, False, True],
        [True, False, False, False, False],
    ]
    assert claim.names == ("j2/effort", "j0/position", "j2/damping")


def test_claim_table_mask_marks_exactly_the_claimed_cells(table: InterfaceTable) -> None:
    claim = table.command_claim(["j3/velocity", "j1/stiffness"])
    full = claim.table_mask(4)
    assert full.shape == (4, 5)
    assert sorted(map(tuple, np.argwhere(full).tolist())) == [(1, STIFFNESS), (3, VELOCITY)]


# ----------------------------------------------------------------------------- loans


def test_contiguous_full_claim_is_a_view_of_the_table(table: InterfaceTable) -> None:
    claim = table.command_claim(all_command_interfaces(["j1", "j2"]))
    loan = Loan(table.commands, claim)
    assert loan.is_view
    assert np.shares_memory(loan.array, table.commands)
    assert np.array_equal(loan.array, table.commands[1:3])
    loan.array[:] = 7.0
    assert np.all(table.commands[1:3] == 7.0)
    assert table.commands[0, 0] == 0.0 and table.commands[3, 0] == 15.0


def test_full_claim_of_every_state_interface_is_a_view(table: InterfaceTable) -> None:
    loan = Loan(table.states, table.state_claim(all_state_interfaces(JOINTS)))
    assert loan.is_view
    table.states[2, VELOCITY] = 42.0
    assert loan.array[2, VELOCITY] == 42.0


def test_non_contiguous_claim_gets_a_private_buffer_with_pull_and_push(
    table: InterfaceTable,
) -> None:
    claim = table.command_claim(all_command_interfaces(["j0", "j2"]))
    loan = Loan(table.commands, claim)
    assert not loan.is_view
    assert not np.shares_memory(loan.array, table.commands)
    assert loan.array.shape == (2, 5)
    before = table.commands.copy()

    loan.pull()
    assert np.array_equal(loan.array, before[[0, 2]])

    loan.array[:] = -1.0
    assert np.array_equal(table.commands, before), "the buffer must not touch the table"
    loan.push()
    expected = before.copy()
    expected[[0, 2]] = -1.0
    assert np.array_equal(table.commands, expected)


def test_reversed_joint_order_gets_a_private_buffer_in_the_controllers_order(
    table: InterfaceTable,
) -> None:
    loan = Loan(table.commands, table.command_claim(all_command_interfaces(["j1", "j0"])))
    assert not loan.is_view
    loan.pull()
    assert np.array_equal(loan.array, table.commands[[1, 0]])
    loan.array[0] = 100.0  # the controller's row 0 is robot joint j1
    loan.push()
    assert np.all(table.commands[1] == 100.0)
    assert table.commands[0, 0] == 0.0


def test_partial_claim_of_contiguous_joints_gets_a_private_buffer(
    table: InterfaceTable,
) -> None:
    claim = table.command_claim(["j0/position", "j1/position"])
    loan = Loan(table.commands, claim)
    assert not loan.is_view, "a view would let the controller write interfaces it never claimed"


def test_push_of_a_partial_claim_writes_only_the_claimed_cells(table: InterfaceTable) -> None:
    claim = table.command_claim(["j1/position", "j1/damping", "j3/effort"])
    loan = Loan(table.commands, claim)
    before = table.commands.copy()
    loan.pull()
    loan.array[:] = np.nan  # the controller scribbles over its whole buffer
    loan.push()
    changed = np.argwhere(table.commands != before)  # NaN != x, so written cells show up
    assert sorted(map(tuple, changed.tolist())) == [(1, POSITION), (1, DAMPING), (3, EFFORT)]


def test_partial_state_claim_pull_refreshes_the_buffer(table: InterfaceTable) -> None:
    loan = Loan(table.states, table.state_claim(["j2/position"]))
    assert not loan.is_view
    loan.pull()
    assert loan.array[0, POSITION] == table.states[2, POSITION]
    table.states[2, POSITION] = 9.5
    assert loan.array[0, POSITION] != 9.5
    loan.pull()
    assert loan.array[0, POSITION] == 9.5


def test_empty_claim_has_an_empty_array_and_pull_push_do_nothing(
    table: InterfaceTable,
) -> None:
    loan = Loan(table.commands, table.command_claim([]))
    before = table.commands.copy()
    assert loan.array.shape == (0, 5)
    loan.pull()
    loan.push()
    assert np.array_equal(table.commands, before)
