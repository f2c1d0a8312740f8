"""bar/RemotePolicyController against the seed: validated commands, staleness from arrival."""

from __future__ import annotations

import logging
import math
import threading
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from bar.control import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY, ReturnType
from bar.controllers import RemotePolicyController, RemotePolicyParams, remote_policy
from bar.msgs import Header, MITCommand

from .conftest import JOINTS, N, Rig

NAME = "remote_policy_controller"
TYPE = "bar/RemotePolicyController"
COMMAND_TOPIC = "/remote_policy_controller/command"
REPORT_LOGGER = f"bar.controller.{NAME}.rejections"

MEASURED = [0.3, -0.2, 0.9, 1.4]


def command(k: float = 1.0, stamp: float = 0.0, **overrides: Any) -> MITCommand:
    """A valid command whose every value is derived from ``k``."""
    fields: dict[str, Any] = {
        "position": np.array([0.1, -0.1, 0.2, 0.4]) * k,
        "velocity": np.array([0.5, 0.5, -0.5, 1.0]) * k,
        "effort": np.array([1.0, 2.0, -1.0, 0.5]) * k,
        "stiffness": np.array([60.0, 50.0, 30.0, 20.0]) * k,
        "damping": np.array([2.0, 1.5, 1.0, 0.5]) * k,
    }
    fields.update(overrides)
    joint_names = fields.pop("joint_names", list(JOINTS))
    return MITCommand(Header(stamp), joint_names, **fields)


def as_table(msg: MITCommand) -> np.ndarray:
    return np.column_stack(
        [msg.position, msg.velocity, msg.effort, msg.stiffness, msg.damping]
    ).astype(float)


def passive(damping: float = 1.0) -> np.ndarray:
    row = np.zeros((N, 5))
    row[:, POSITION] = MEASURED
    row[:, DAMPING] = damping
    return row


def held(msg: MITCommand) -> np.ndarray:
    row = np.zeros((N, 5))
    row[:, POSITION] = msg.position
    row[:, STIFFNESS] = msg.stiffness
    row[:, DAMPING] = msg.damping
    return row


class Remote:
    """The rig with an active remote policy controller and a command publisher."""

    def __init__(self, rig: Rig, **params: Any) -> None:
        self.rig = rig
        controller = rig.add(NAME, TYPE, {"joints": list(JOINTS), **params})
        assert isinstance(controller, RemotePolicyController)
        self.controller = controller
        self.pub = rig.bus.publisher(COMMAND_TOPIC)
        rig.set_state(position=MEASURED)
        rig.t = 1.0
        rig.switch(activate=[NAME])

    def send_at(self, t: float, msg: MITCommand) -> None:
        """Deliver ``msg`` with the clock at ``t`` (its arrival time)."""
        self.rig.t = t
        self.pub.publish(msg)

    def update_at(self, t: float) -> np.ndarray:
        self.rig.update_at(t)
        return self.rig.commands.copy()


@pytest.fixture
def remote(rig: Rig) -> Remote:
    return Remote(rig)


@pytest.fixture
def hold(rig: Rig) -> Remote:
    return Remote(rig, stale_command_policy="hold")


def test_type_name_resolves_to_remote_policy_controller(remote: Remote) -> None:
    assert isinstance(remote.rig.controller(NAME), RemotePolicyController)


def test_claims_all_five_interfaces_of_every_joint(remote: Remote) -> None:
    (info,) = remote.rig.manager.list_controllers()
    assert len(info.claimed_interfaces) == 5 * N


def test_a_valid_command_on_the_private_command_topic_is_written(remote: Remote) -> None:
    msg = command(1.0)
    remote.send_at(1.0, msg)
    np.testing.assert_allclose(remote.update_at(1.01), as_table(msg))
    assert remote.controller.accepted == 1
    assert remote.controller.rejected == 0


def test_the_newest_valid_command_wins(remote: Remote) -> None:
    remote.send_at(1.0, command(1.0))
    remote.send_at(1.001, command(2.0))
    np.testing.assert_allclose(remote.update_at(1.002), as_table(command(2.0)))


def test_without_any_command_it_is_passive(remote: Remote) -> None:
    np.testing.assert_allclose(remote.update_at(1.0), passive())
    assert remote.controller.stale_events == 0


# ----------------------------------------------------------------- rejection
BAD_COMMANDS = {
    "reordered joint_names": command(joint_names=[JOINTS[1], JOINTS[0], *JOINTS[2:]]),
    "missing joint name": command(joint_names=list(JOINTS[:3])),
    "unknown joint name": command(joint_names=[*JOINTS[:3], "wrist"]),
    "short position": command(position=np.zeros(N - 1)),
    "long velocity": command(velocity=np.zeros(N + 1)),
    "short effort": command(effort=np.zeros(N - 1)),
    "empty stiffness": command(stiffness=np.zeros(0)),
    "2-D damping": command(damping=np.ones((N, 1))),
    "NaN position": command(position=np.array([0.0, math.nan, 0.0, 0.0])),
    "inf velocity": command(velocity=np.array([0.0, 0.0, math.inf, 0.0])),
    "-inf effort": command(effort=np.array([-math.inf, 0.0, 0.0, 0.0])),
    "NaN stiffness": command(stiffness=np.array([1.0, 1.0, 1.0, math.nan])),
    "inf damping": command(damping=np.array([math.inf, 1.0, 1.0, 1.0])),
    "non-numeric position": command(position=["a", "b", "c", "d"]),
    "ragged velocity": command(velocity=[[1.0, 2.0], [3.0]]),
    "missing effort": command(effort=None),
    "joint_names not a list": command(joint_names=None),
}


@pytest.mark.parametrize("msg", BAD_COMMANDS.values(), ids=BAD_COMMANDS.keys())
def test_a_malformed_command_is_rejected_counted_and_never_written(
    remote: Remote, msg: MITCommand, caplog: pytest.LogCaptureFixture
) -> None:
    remote.send_at(1.0, msg)
    assert remote.controller.rejected == 1
    assert remote.controller.accepted == 0
    assert sum(remote.controller.rejections.values()) == 1
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]  # no traceback
    np.testing.assert_allclose(remote.update_at(1.001), passive())


@pytest.mark.parametrize("msg", BAD_COMMANDS.values(), ids=BAD_COMMANDS.keys())
def test_a_malformed_command_keeps_the_previous_safe_output(
    remote: Remote, msg: MITCommand
) -> None:
    good = command(1.0)
    remote.send_at(1.0, good)
    remote.update_at(1.001)
    remote.send_at(1.002, msg)
    np.testing.assert_allclose(remote.update_at(1.003), as_table(good))


def test_rejections_are_counted_by_reason(remote: Remote) -> None:
    remote.send_at(1.0, command(joint_names=list(reversed(JOINTS))))
    remote.send_at(1.0, command(joint_names=list(reversed(JOINTS))))
    remote.send_at(1.0, command(position=np.full(N, math.nan)))
    remote.send_at(1.0, command(stiffness=np.zeros(2)))
    c = remote.controller
    assert c.rejected == 4
    assert c.rejections["joint_names differ from the claimed order"] == 2
    assert c.rejections["position holds a non-finite value"] == 1
    assert c.rejections["stiffness has shape (2,); joints has 4"] == 1


def test_a_burst_of_bad_commands_logs_at_most_one_warning_per_second(
    remote: Remote, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger=REPORT_LOGGER)
    begin = time.monotonic()
    for _ in range(100):
        remote.send_at(1.0, command(position=np.full(N, math.nan)))
    elapsed = time.monotonic() - begin
    reports = [r for r in caplog.records if r.name == REPORT_LOGGER]
    assert remote.controller.rejected == 100
    assert 1 <= len(reports) <= 1 + math.floor(elapsed / remote_policy.REPORT_INTERVAL_S)
    assert all(r.levelno == logging.WARNING for r in reports)


def test_the_next_report_summarises_what_was_rejected_since_the_last(
    remote: Remote, caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = SimpleNamespace(now=50.0)
    monkeypatch.setattr(remote_policy, "_time", SimpleNamespace(monotonic=lambda: fake.now))
    caplog.set_level(logging.WARNING, logger=REPORT_LOGGER)
    bad = command(position=np.full(N, math.nan))
    for _ in range(100):
        remote.send_at(1.0, bad)
    assert len(caplog.records) == 1
    assert "rejected 1 MITCommand(s)" in caplog.records[0].getMessage()

    fake.now += 0.999
    remote.send_at(1.0, bad)
    assert len(caplog.records) == 1

    fake.now += 0.001
    remote.send_at(1.0, bad)
    assert len(caplog.records) == 2
    message = caplog.records[1].getMessage()
    assert "rejected 101 MITCommand(s) since last report (102 in all)" in message
    assert "position holds a non-finite value" in message


# ----------------------------------------------------------------- staleness
def test_staleness_is_measured_from_arrival_not_from_the_header_stamp(remote: Remote) -> None:
    ancient = command(1.0, stamp=-1.0e6)
    remote.send_at(500.0, ancient)
    np.testing.assert_allclose(remote.update_at(500.05), as_table(ancient))


def test_a_header_stamp_from_the_future_does_not_keep_a_command_fresh(remote: Remote) -> None:
    remote.send_at(1.0, command(1.0, stamp=1.0e6))
    np.testing.assert_allclose(remote.update_at(1.2), passive())


def test_a_command_older_than_the_default_100_ms_by_arrival_is_stale(remote: Remote) -> None:
    msg = command(1.0, stamp=1.19)  # a stamp that would look fresh at 1.2
    remote.send_at(1.0, msg)
    np.testing.assert_allclose(remote.update_at(1.099), as_table(msg))
    np.testing.assert_allclose(remote.update_at(1.101), passive())


def test_the_staleness_window_includes_its_boundary(rig: Rig) -> None:
    remote = Remote(rig, stale_command_timeout_ms=125)  # 0.125 s is exact in binary
    msg = command(1.0)
    remote.send_at(1.0, msg)
    np.testing.assert_allclose(remote.update_at(1.125), as_table(msg))
    np.testing.assert_allclose(remote.update_at(1.126), passive())


def test_a_configured_timeout_is_used(rig: Rig) -> None:
    remote = Remote(rig, stale_command_timeout_ms=20)
    msg = command(1.0)
    remote.send_at(1.0, msg)
    np.testing.assert_allclose(remote.update_at(1.015), as_table(msg))
    np.testing.assert_allclose(remote.update_at(1.025), passive())


def test_rejected_commands_do_not_refresh_staleness(remote: Remote) -> None:
    remote.send_at(1.0, command(1.0))
    for k in range(1, 20):
        remote.send_at(1.0 + 0.01 * k, command(position=np.full(N, math.nan)))
    np.testing.assert_allclose(remote.update_at(1.19), passive())


def test_passive_writes_measured_position_and_passive_damping_only(rig: Rig) -> None:
    remote = Remote(rig, passive_damping=2.5)
    remote.send_at(1.0, command(1.0))
    remote.update_at(1.01)
    moved = [0.5, 0.5, -0.5, -0.5]
    rig.set_state(position=moved, velocity=[1.0, 1.0, 1.0, 1.0])
    out = remote.update_at(1.5)
    np.testing.assert_allclose(out[:, POSITION], moved)
    np.testing.assert_allclose(out[:, DAMPING], 2.5)
    assert not out[:, [VELOCITY, EFFORT, STIFFNESS]].any()


def test_passive_tracks_the_measured_position_every_tick(remote: Remote) -> None:
    for k in range(4):
        position = [0.1 * k] * N
        remote.rig.set_state(position=position)
        np.testing.assert_allclose(remote.update_at(1.0 + k)[:, POSITION], position)


def test_a_fresh_command_after_staleness_is_written_again(remote: Remote) -> None:
    remote.send_at(1.0, command(1.0))
    remote.update_at(1.5)
    msg = command(2.0)
    remote.send_at(1.6, msg)
    np.testing.assert_allclose(remote.update_at(1.61), as_table(msg))


def test_stale_events_count_fresh_to_stale_transitions(remote: Remote) -> None:
    c = remote.controller
    remote.update_at(1.0)
    assert c.stale_events == 0  # never fresh, so never went stale
    remote.send_at(1.0, command(1.0))
    remote.update_at(1.01)
    remote.update_at(1.02)
    assert c.stale_events == 0
    remote.update_at(1.2)
    assert c.stale_events == 1
    remote.update_at(1.3)
    remote.update_at(1.4)
    assert c.stale_events == 1
    remote.send_at(1.5, command(1.0))
    remote.update_at(1.51)
    remote.update_at(1.7)
    assert c.stale_events == 2


def test_hold_keeps_the_last_valid_position_and_gains_with_zero_velocity_and_effort(
    hold: Remote,
) -> None:
    msg = command(1.0)
    hold.send_at(1.0, msg)
    np.testing.assert_allclose(hold.update_at(1.01), as_table(msg))
    hold.rig.set_state(position=[1.0, 1.0, 1.0, 1.0])
    for t in (1.2, 2.0, 10.0):
        np.testing.assert_allclose(hold.update_at(t), held(msg))
    assert hold.controller.stale_events == 1


def test_hold_keeps_the_newest_valid_command_not_a_rejected_one(hold: Remote) -> None:
    hold.send_at(1.0, command(1.0))
    hold.update_at(1.01)
    hold.send_at(1.02, command(2.0))
    hold.update_at(1.03)
    hold.send_at(1.04, command(position=np.full(N, math.nan)))
    np.testing.assert_allclose(hold.update_at(1.5), held(command(2.0)))


def test_hold_before_any_valid_command_behaves_as_passive(rig: Rig) -> None:
    hold = Remote(rig, stale_command_policy="hold", passive_damping=0.7)
    np.testing.assert_allclose(hold.update_at(1.0), passive(0.7))
    hold.send_at(1.0, command(position=np.full(N, math.nan)))
    np.testing.assert_allclose(hold.update_at(1.01), passive(0.7))


def test_hold_forgets_the_previous_activation(hold: Remote) -> None:
    hold.send_at(1.0, command(1.0))
    hold.update_at(1.01)
    hold.rig.switch(deactivate=[NAME])
    hold.rig.t = 5.0
    hold.rig.switch(activate=[NAME])
    np.testing.assert_allclose(hold.update_at(5.0), passive())


# ----------------------------------------------------------------- threading
def test_a_command_published_from_another_thread_reaches_update(remote: Remote) -> None:
    msg = command(1.5)
    remote.rig.t = 2.0
    sender = threading.Thread(target=remote.pub.publish, args=(msg,))
    sender.start()
    sender.join(timeout=10.0)
    assert not sender.is_alive()
    np.testing.assert_allclose(remote.update_at(2.01), as_table(msg))
    assert remote.controller.accepted == 1


def test_commands_streamed_from_another_thread_are_never_torn(remote: Remote) -> None:
    remote.rig.t = 2.0
    count = 300
    messages = [command(1.0 + k / count) for k in range(count)]
    seen: list[float] = []

    def stream() -> None:
        for msg in messages:
            remote.pub.publish(msg)

    sender = threading.Thread(target=stream)
    sender.start()
    while sender.is_alive():
        out = remote.update_at(2.0)
        if out[:, STIFFNESS].any():
            # Every column must come from the same command k.
            k = out[0, STIFFNESS] / 60.0
            np.testing.assert_allclose(out, as_table(command(k)), rtol=1e-12)
            seen.append(k)
        else:
            np.testing.assert_allclose(out, passive())
    sender.join(timeout=10.0)
    assert not sender.is_alive()
    np.testing.assert_allclose(remote.update_at(2.0), as_table(messages[-1]))
    assert seen == sorted(seen)  # the loop never goes back to an older command
    assert remote.controller.accepted == count


# --------------------------------------------------------------------- params
def test_params_names_types_and_defaults_match_the_seed() -> None:
    fields = RemotePolicyParams.model_fields
    assert fields["joints"].is_required()
    assert fields["stale_command_policy"].default == "passive"
    assert fields["stale_command_timeout_ms"].annotation is int
    assert fields["stale_command_timeout_ms"].default == 100
    # bar's documented addition: what "light damping" of the passive policy is.
    assert fields["passive_damping"].annotation is float
    assert fields["passive_damping"].default == 1.0
    assert set(fields) == {
        "joints", "stale_command_policy", "stale_command_timeout_ms", "passive_damping",
    }


@pytest.mark.parametrize("policy", ["passive", "hold"])
def test_params_accept_the_two_stale_policies(policy: str) -> None:
    params = RemotePolicyParams(joints=list(JOINTS), stale_command_policy=policy)  # type: ignore[arg-type]
    assert params.stale_command_policy == policy


def test_params_reject_an_unknown_stale_policy() -> None:
    with pytest.raises(ValidationError, match="stale_command_policy"):
        RemotePolicyParams.model_validate(
            {"joints": list(JOINTS), "stale_command_policy": "freeze"}
        )


@pytest.mark.parametrize("bad", [0, -5, 1.5, math.nan, math.inf])
def test_params_reject_a_timeout_that_is_not_a_positive_whole_number(bad: float) -> None:
    with pytest.raises(ValidationError, match="stale_command_timeout_ms"):
        RemotePolicyParams.model_validate({"joints": list(JOINTS), "stale_command_timeout_ms": bad})


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_params_reject_a_negative_or_non_finite_passive_damping(bad: float) -> None:
    with pytest.raises(ValidationError, match="passive_damping"):
        RemotePolicyParams.model_validate({"joints": list(JOINTS), "passive_damping": bad})


def test_params_forbid_unknown_keys() -> None:
    with pytest.raises(ValidationError, match="stale_timeout"):
        RemotePolicyParams.model_validate({"joints": list(JOINTS), "stale_timeout": 50})


def test_a_command_that_arrived_before_activation_is_never_executed(rig: Rig) -> None:
    controller = rig.add(NAME, TYPE, {"joints": list(JOINTS)})
    pub = rig.bus.publisher(COMMAND_TOPIC)
    rig.set_state(position=MEASURED)
    rig.t = 1.0
    pub.publish(command(3.0))  # the runner kept publishing while we were inactive
    rig.t = 1.01
    rig.switch(activate=[NAME])  # fresh by arrival (10 ms old), but from before activation
    rig.update_at(1.012)
    np.testing.assert_allclose(rig.commands, passive())
    rig.t = 1.014
    pub.publish(command(1.0))
    rig.update_at(1.016)
    np.testing.assert_allclose(rig.commands, as_table(command(1.0)))
    assert controller.accepted == 1 and controller.stale_events == 0
    assert controller.while_inactive == 1  # counted apart, never executed


def test_with_drop_repeats_a_command_stamped_as_the_last_one_is_dropped(remote: Remote) -> None:
    controller = remote.controller
    controller.drop_repeats = True  # bar sim's lockstep: a resend may bring an answer twice
    remote.send_at(1.0, command(1.0, stamp=4.0))
    remote.send_at(1.05, command(1.0, stamp=4.0))  # the runner's cached answer, again
    assert controller.accepted == 1 and controller.repeats == 1
    remote.update_at(1.09)
    # The repeat did not refresh the arrival: stale 100 ms after the first copy arrived.
    np.testing.assert_allclose(remote.update_at(1.101), passive())
    remote.send_at(1.102, command(2.0, stamp=4.02))
    np.testing.assert_allclose(remote.update_at(1.103), as_table(command(2.0)))
    assert controller.accepted == 2


def test_without_drop_repeats_an_identical_stamp_is_a_new_command(remote: Remote) -> None:
    remote.send_at(1.0, command(1.0))
    remote.send_at(1.05, command(1.0))  # a sender that never stamps: each one counts
    assert remote.controller.accepted == 2 and remote.controller.repeats == 0
    np.testing.assert_allclose(remote.update_at(1.101), as_table(command(1.0)))


def test_a_failed_controller_returns_error_until_the_next_activation(rig: Rig) -> None:
    remote = Remote(rig)
    remote.send_at(1.0, command(1.0))
    remote.controller.fail("the runner did not answer")
    assert remote.controller.update(1.001, 0.002) is ReturnType.ERROR
    rig.switch(deactivate=[NAME])
    rig.switch(activate=[NAME])
    assert remote.controller.failure == ""
    assert remote.controller.update(1.003, 0.002) is ReturnType.OK
