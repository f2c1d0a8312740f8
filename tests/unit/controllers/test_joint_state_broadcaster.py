"""bar/JointStateBroadcaster: claims no command interface, publishes measured joint states."""

from __future__ import annotations

import tracemalloc
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from bar.control import DAMPING, POSITION, JointLimits, LifecycleState
from bar.controllers import JointStateBroadcaster, JointStateBroadcasterParams
from bar.msgs import JointState
from bar.transport import Bus

from .conftest import JOINTS, N, Rig

NAME = "joint_state_broadcaster"
TYPE = "bar/JointStateBroadcaster"
TOPIC = "/lite/joint_states"

POSITIONS = [0.1, -0.2, 0.3, -0.4]
VELOCITIES = [1.0, 2.0, 3.0, 4.0]
EFFORTS = [-5.0, 6.0, -7.0, 8.0]


def add_broadcaster(rig: Rig, **params: Any) -> JointStateBroadcaster:
    controller = rig.add(NAME, TYPE, params)
    assert isinstance(controller, JointStateBroadcaster)
    return controller


def listen(rig: Rig, topic: str = TOPIC) -> list[JointState]:
    received: list[JointState] = []
    rig.bus.subscribe(topic, received.append)
    return received


class CountingBus(Bus):
    """A real bus that also counts what is published on each topic."""

    def __init__(self) -> None:
        super().__init__()
        self.published: dict[str, int] = {}

    def _publish(self, topic: str, qos: Any, message: Any) -> None:
        self.published[topic] = self.published.get(topic, 0) + 1
        super()._publish(topic, qos, message)


def test_type_name_resolves_to_the_broadcaster(rig: Rig) -> None:
    assert isinstance(add_broadcaster(rig), JointStateBroadcaster)


def test_claims_no_command_interface_but_reads_every_state_interface(rig: Rig) -> None:
    add_broadcaster(rig)
    (info,) = rig.manager.list_controllers()
    assert info.claimed_interfaces == ()
    assert not rig.manager.holds_commands(NAME)
    assert set(info.required_state_interfaces) == {
        f"{j}/{i}" for j in JOINTS for i in ("position", "velocity", "effort")
    }


def test_publishes_measured_joint_states_in_robot_order(rig: Rig) -> None:
    add_broadcaster(rig)
    received = listen(rig)
    rig.switch(activate=[NAME])
    rig.set_state(position=POSITIONS, velocity=VELOCITIES, effort=EFFORTS)
    rig.update_at(3.5)
    (msg,) = received
    assert msg.name == list(JOINTS)
    np.testing.assert_array_equal(msg.position, POSITIONS)
    np.testing.assert_array_equal(msg.velocity, VELOCITIES)
    np.testing.assert_array_equal(msg.effort, EFFORTS)
    assert msg.header.stamp == 3.5


def test_publishes_every_update_with_the_state_of_that_tick(rig: Rig) -> None:
    add_broadcaster(rig)
    received = listen(rig)
    rig.switch(activate=[NAME])
    for k in range(3):
        rig.set_state(position=[float(k)] * N)
        rig.step()
    assert [m.position.tolist() for m in received] == [[0.0] * N, [1.0] * N, [2.0] * N]


def test_a_published_message_does_not_change_when_the_state_does(rig: Rig) -> None:
    add_broadcaster(rig)
    received = listen(rig)
    rig.switch(activate=[NAME])
    rig.set_state(position=POSITIONS)
    rig.step()
    rig.set_state(position=[9.0] * N)
    np.testing.assert_array_equal(received[0].position, POSITIONS)


def test_configured_joints_are_published_in_their_listed_order(rig: Rig) -> None:
    add_broadcaster(rig, joints=[JOINTS[2], JOINTS[0]])
    received = listen(rig)
    rig.switch(activate=[NAME])
    rig.set_state(position=POSITIONS, velocity=VELOCITIES, effort=EFFORTS)
    rig.step()
    (msg,) = received
    assert msg.name == [JOINTS[2], JOINTS[0]]
    np.testing.assert_array_equal(msg.position, [POSITIONS[2], POSITIONS[0]])
    np.testing.assert_array_equal(msg.effort, [EFFORTS[2], EFFORTS[0]])


def test_a_configured_topic_is_used(rig: Rig) -> None:
    add_broadcaster(rig, topic="/other/joint_states")
    default, other = listen(rig), listen(rig, "/other/joint_states")
    rig.switch(activate=[NAME])
    rig.step()
    assert (len(default), len(other)) == (0, 1)


def test_publishes_nothing_when_nobody_subscribes() -> None:
    bus = CountingBus()
    rig = Rig(bus=bus)
    add_broadcaster(rig)
    rig.switch(activate=[NAME])
    rig.step(10)
    assert bus.published.get(TOPIC, 0) == 0
    listen(rig)
    rig.step(3)
    assert bus.published[TOPIC] == 3


def _peak_allocation(update: Any, ticks: int) -> int:
    """Peak bytes allocated above the starting level while running ``update`` ``ticks`` times."""
    update(0.0, 0.002)  # warm up any lazy state outside the measurement
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base, _ = tracemalloc.get_traced_memory()
        for k in range(ticks):
            update(k * 0.002, 0.002)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - base


def test_allocates_no_message_when_nobody_subscribes() -> None:
    many = [f"j{i}" for i in range(256)]
    limits = [JointLimits(j, -3.0, 3.0, 30.0, 100.0, 500.0, 50.0) for j in many]
    rig = Rig(limits)
    broadcaster = add_broadcaster(rig)
    rig.switch(activate=[NAME])
    message_bytes = 3 * len(many) * 8  # three float64 arrays, not counting their headers

    idle = _peak_allocation(broadcaster.update, 100)
    rig.bus.subscribe(TOPIC, lambda msg: None)
    busy = _peak_allocation(broadcaster.update, 100)

    assert busy >= message_bytes  # the measurement does see a message being built
    assert idle < message_bytes // 8


def test_runs_alongside_a_mode_controller(rig: Rig) -> None:
    add_broadcaster(rig)
    rig.add("damping_controller", "bar/DampingController",
            {"joints": list(JOINTS), "damping": [1.0, 2.0, 3.0, 4.0]})
    received = listen(rig)
    rig.set_state(position=POSITIONS)
    rig.switch(activate=[NAME, "damping_controller"])
    rig.step()
    assert set(rig.manager.active_controllers()) == {NAME, "damping_controller"}
    assert len(received) == 1
    np.testing.assert_allclose(rig.commands[:, POSITION], POSITIONS)
    np.testing.assert_allclose(rig.commands[:, DAMPING], [1.0, 2.0, 3.0, 4.0])


def test_keeps_running_across_mode_switches(rig: Rig) -> None:
    add_broadcaster(rig)
    rig.add("zero_torque_controller", "bar/ZeroTorqueController", {"joints": list(JOINTS)})
    rig.add("damping_controller", "bar/DampingController", {"joints": list(JOINTS)})
    received = listen(rig)
    rig.switch(activate=[NAME, "zero_torque_controller"])
    rig.step()
    rig.switch(activate=["damping_controller"], deactivate=["zero_torque_controller"])
    rig.step()
    assert rig.controller(NAME).lifecycle_state is LifecycleState.ACTIVE
    assert len(received) == 2


# --------------------------------------------------------------------- params
def test_params_defaults() -> None:
    fields = JointStateBroadcasterParams.model_fields
    assert set(fields) == {"joints", "topic"}
    assert fields["joints"].get_default(call_default_factory=True) == []
    assert fields["topic"].default == TOPIC
    assert JointStateBroadcasterParams().joints == []


def test_params_forbid_unknown_keys() -> None:
    with pytest.raises(ValidationError, match="publish_rate"):
        JointStateBroadcasterParams.model_validate({"publish_rate": 50.0})


def test_params_reject_a_joint_listed_twice() -> None:
    with pytest.raises(ValidationError, match="listed twice"):
        JointStateBroadcasterParams(joints=["knee", "knee"])
