"""bar/StandbyController against the seed: pose sequence, gain ramp, latched ~/state."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from bar.control import (
    DAMPING,
    EFFORT,
    POSITION,
    STIFFNESS,
    VELOCITY,
    ControllerLoadError,
)
from bar.controllers import StandbyController, StandbyParams
from bar.msgs import StandbyState
from bar.transport import latched

from .conftest import JOINTS, N, Rig

NAME = "standby_controller"
TYPE = "bar/StandbyController"
STATE_TOPIC = "/standby_controller/state"

CAPTURED = np.array([0.2, -0.4, 0.6, 1.0])
POSE_0 = np.zeros(N)
POSE_1 = np.array([-0.5, 0.25, 1.0, 1.5])
DURATIONS = [1.0, 2.0]
TARGET_STIFFNESS = np.array([100.0, 80.0, 40.0, 20.0])
TARGET_DAMPING = np.array([4.0, 3.0, 2.0, 1.0])
T_ACTIVATE = 10.0


def standby_params(**overrides: Any) -> dict[str, Any]:
    params: dict[str, Any] = {
        "joints": list(JOINTS),
        "target_stiffness": TARGET_STIFFNESS.tolist(),
        "target_damping": TARGET_DAMPING.tolist(),
        "segment_durations": list(DURATIONS),
        "pose_segment_0": POSE_0.tolist(),
        "pose_segment_1": POSE_1.tolist(),
    }
    params.update(overrides)
    return {k: v for k, v in params.items() if v is not None}


def add_standby(rig: Rig, **overrides: Any) -> StandbyController:
    controller = rig.add(NAME, TYPE, standby_params(**overrides))
    assert isinstance(controller, StandbyController)
    return controller


def start(rig: Rig, at: float = T_ACTIVATE) -> None:
    """Activate at ``at`` with the robot at CAPTURED and run the first tick there."""
    rig.set_state(position=CAPTURED)
    rig.t = at
    rig.switch(activate=[NAME])
    rig.update_at(at)


def expected_position(elapsed: float) -> np.ndarray:
    """The seed's formula, written out independently of the controller."""
    d0, d1 = DURATIONS
    if elapsed < d0:
        return CAPTURED + (POSE_0 - CAPTURED) * (elapsed / d0)
    if elapsed < d0 + d1:
        return POSE_0 + (POSE_1 - POSE_0) * ((elapsed - d0) / d1)
    return POSE_1


def expected_ramp(elapsed: float) -> float:
    return min(1.0, elapsed / DURATIONS[0])


class StateLog:
    """A transient-local subscriber to ~/state, as the mode manager has."""

    def __init__(self, rig: Rig) -> None:
        self.messages: list[StandbyState] = []
        rig.bus.subscribe(STATE_TOPIC, self.messages.append, latched())

    @property
    def last(self) -> StandbyState:
        return self.messages[-1]


def test_type_name_resolves_to_standby_controller(rig: Rig) -> None:
    assert isinstance(add_standby(rig), StandbyController)


def test_claims_all_five_interfaces_of_every_joint(rig: Rig) -> None:
    add_standby(rig)
    assert len(rig.manager.list_controllers()[0].required_command_interfaces) == 5 * N


def test_first_tick_holds_the_captured_position_with_zero_gains_so_it_never_snaps(
    rig: Rig,
) -> None:
    add_standby(rig)
    start(rig)
    np.testing.assert_allclose(rig.commands[:, POSITION], CAPTURED)
    assert not rig.commands[:, [VELOCITY, EFFORT, STIFFNESS, DAMPING]].any()


@pytest.mark.parametrize(
    "elapsed",
    [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 2.999, 3.0, 3.5, 10.0],
    ids=lambda e: f"t+{e}",
)
def test_position_follows_linear_interpolation_through_the_pose_segments(
    rig: Rig, elapsed: float
) -> None:
    add_standby(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + elapsed)
    np.testing.assert_allclose(rig.commands[:, POSITION], expected_position(elapsed), atol=1e-12)


@pytest.mark.parametrize("elapsed", [0.0, 0.25, 0.5, 0.999, 1.0, 1.5, 3.0, 5.0])
def test_stiffness_and_damping_ramp_from_zero_to_target_during_the_first_segment_only(
    rig: Rig, elapsed: float
) -> None:
    add_standby(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + elapsed)
    ramp = expected_ramp(elapsed)
    np.testing.assert_allclose(rig.commands[:, STIFFNESS], TARGET_STIFFNESS * ramp)
    np.testing.assert_allclose(rig.commands[:, DAMPING], TARGET_DAMPING * ramp)


def test_segment_boundaries_are_continuous(rig: Rig) -> None:
    add_standby(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 1.0 - 1e-9)
    before = rig.commands[:, POSITION].copy()
    rig.update_at(T_ACTIVATE + 1.0)
    at_boundary = rig.commands[:, POSITION].copy()
    np.testing.assert_allclose(at_boundary, POSE_0, atol=1e-12)
    np.testing.assert_allclose(before, at_boundary, atol=1e-6)


def test_velocity_and_effort_are_zero_throughout(rig: Rig) -> None:
    add_standby(rig)
    start(rig)
    rig.set_state(velocity=[1.0, 2.0, 3.0, 4.0], effort=[1.0, 1.0, 1.0, 1.0])
    for k in range(1, 9):
        rig.update_at(T_ACTIVATE + 0.5 * k)
        assert not rig.commands[:, [VELOCITY, EFFORT]].any()


def test_holds_the_last_pose_at_target_gains_after_the_sequence(rig: Rig) -> None:
    controller = add_standby(rig)
    start(rig)
    for elapsed in (3.0, 4.0, 60.0):
        rig.set_state(position=[0.0] * N)  # the measured position does not matter any more
        rig.update_at(T_ACTIVATE + elapsed)
        np.testing.assert_allclose(rig.commands[:, POSITION], POSE_1)
        np.testing.assert_allclose(rig.commands[:, STIFFNESS], TARGET_STIFFNESS)
        np.testing.assert_allclose(rig.commands[:, DAMPING], TARGET_DAMPING)
    assert controller.is_finished
    assert controller.progress == 1.0
    assert controller.segment == len(DURATIONS) - 1


def test_while_holding_the_whole_command_is_rewritten_every_tick(rig: Rig) -> None:
    add_standby(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 3.5)  # finished: holding
    held = rig.commands.copy()
    rig.commands[:] = 7.0  # anything that wrote the table between ticks is undone
    rig.update_at(T_ACTIVATE + 3.502)
    np.testing.assert_array_equal(rig.commands, held)
    np.testing.assert_allclose(held[:, POSITION], POSE_1)
    assert not held[:, [VELOCITY, EFFORT]].any()


def test_state_is_published_at_state_publish_rate_while_holding(rig: Rig) -> None:
    add_standby(rig, state_publish_rate=50.0)
    log = StateLog(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 3.5)
    assert log.last.is_finished
    before = len(log.messages)
    rig.step(250)  # 0.5 s of holding at 500 Hz
    assert 24 <= len(log.messages) - before <= 26
    assert all(m.is_finished and m.progress == 1.0 for m in log.messages[before:])


def test_a_single_segment_sequence_goes_from_captured_to_its_pose(rig: Rig) -> None:
    add_standby(rig, segment_durations=[2.0], pose_segment_1=None, pose_segment_0=POSE_1.tolist())
    start(rig)
    rig.update_at(T_ACTIVATE + 1.0)
    np.testing.assert_allclose(rig.commands[:, POSITION], (CAPTURED + POSE_1) / 2)
    np.testing.assert_allclose(rig.commands[:, STIFFNESS], TARGET_STIFFNESS / 2)
    rig.update_at(T_ACTIVATE + 2.0)
    np.testing.assert_allclose(rig.commands[:, POSITION], POSE_1)


def test_reactivation_recaptures_and_restarts_the_sequence(rig: Rig) -> None:
    add_standby(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 5.0)
    rig.switch(deactivate=[NAME])

    elsewhere = np.array([1.0, 1.0, -1.0, -1.0])
    rig.set_state(position=elsewhere)
    t1 = 20.0
    rig.t = t1
    rig.switch(activate=[NAME])
    rig.update_at(t1)
    np.testing.assert_allclose(rig.commands[:, POSITION], elsewhere)
    assert not rig.commands[:, STIFFNESS].any()
    rig.update_at(t1 + 0.5)
    np.testing.assert_allclose(rig.commands[:, POSITION], elsewhere + (POSE_0 - elsewhere) * 0.5)


# ------------------------------------------------------------------ ~/state
def test_state_is_published_unfinished_on_activation(rig: Rig) -> None:
    add_standby(rig)
    log = StateLog(rig)
    rig.set_state(position=CAPTURED)
    rig.switch(activate=[NAME])
    assert log.last.is_finished is False
    assert log.last.segment == 0
    assert log.last.progress == 0.0


def test_state_reports_segment_and_progress_while_playing(rig: Rig) -> None:
    add_standby(rig)
    log = StateLog(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 0.75)
    assert (log.last.segment, log.last.progress, log.last.is_finished) == (0, 0.25, False)
    rig.update_at(T_ACTIVATE + 1.5)
    assert (log.last.segment, log.last.progress, log.last.is_finished) == (1, 0.5, False)
    assert log.last.header.stamp == T_ACTIVATE + 1.5


def test_state_turns_finished_when_the_last_pose_is_reached(rig: Rig) -> None:
    add_standby(rig)
    log = StateLog(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 2.999)
    assert log.last.is_finished is False
    rig.update_at(T_ACTIVATE + 3.0)
    assert log.last.is_finished is True
    assert log.last.progress == 1.0
    assert log.last.segment == 1


def test_late_subscriber_sees_is_finished_on_the_transient_local_topic(rig: Rig) -> None:
    add_standby(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 3.0)
    rig.update_at(T_ACTIVATE + 3.001)
    late = StateLog(rig)  # joins after standby finished
    assert len(late.messages) == 1
    assert late.last.is_finished is True


def test_new_activation_publishes_unfinished_and_late_subscribers_see_it(rig: Rig) -> None:
    add_standby(rig)
    early = StateLog(rig)
    start(rig)
    rig.update_at(T_ACTIVATE + 4.0)
    assert early.last.is_finished is True
    rig.switch(deactivate=[NAME])

    rig.t = 30.0
    rig.switch(activate=[NAME])
    assert early.last.is_finished is False
    late = StateLog(rig)
    assert late.last.is_finished is False
    rig.update_at(30.0)
    rig.update_at(30.5)
    assert early.last.is_finished is False
    assert rig.controller(NAME).is_finished is False  # type: ignore[attr-defined]


def test_state_is_published_at_state_publish_rate_between_segment_changes(rig: Rig) -> None:
    add_standby(rig, state_publish_rate=50.0)
    log = StateLog(rig)
    start(rig)
    before = len(log.messages)
    rig.step(250)  # 0.5 s of simulated time at 500 Hz, inside segment 0
    published = len(log.messages) - before
    assert 24 <= published <= 26


# --------------------------------------------------------------------- params
def test_params_names_and_types_match_the_seed() -> None:
    fields = StandbyParams.model_fields
    for name in ("joints", "target_stiffness", "target_damping", "segment_durations"):
        assert fields[name].is_required(), name
    for name in ("target_stiffness", "target_damping", "segment_durations"):
        assert fields[name].annotation == list[float], name
    # bar's additions, with their defaults.
    assert fields["state_publish_rate"].default == 50.0


def test_params_gather_pose_segment_parameters_by_index() -> None:
    params = StandbyParams.model_validate(standby_params())
    assert params.pose_segments == {0: POSE_0.tolist(), 1: POSE_1.tolist()}
    assert set(params.poses()) == {"pose_segment_0", "pose_segment_1"}


def test_params_reject_a_missing_pose_segment_naming_it() -> None:
    with pytest.raises(ValidationError, match="pose_segment_1 is missing"):
        StandbyParams.model_validate(standby_params(pose_segment_1=None))


def test_params_reject_an_extra_pose_segment_naming_it() -> None:
    with pytest.raises(ValidationError, match="pose_segment_2 has no segment"):
        StandbyParams.model_validate(standby_params(pose_segment_2=[0.0] * N))


def test_params_reject_a_pose_segment_of_the_wrong_length_naming_it() -> None:
    with pytest.raises(ValidationError, match="pose_segment_1 has 3 values; joints has 4"):
        StandbyParams.model_validate(standby_params(pose_segment_1=[0.0, 0.0, 0.0]))


@pytest.mark.parametrize(
    "key", ["pose_segmnt_1", "pose_segment_x", "pose_segment_-1", "pose_segment_01", "poses"]
)
def test_params_reject_an_unknown_key_naming_it(key: str) -> None:
    with pytest.raises(ValidationError, match=key):
        StandbyParams.model_validate(standby_params(**{key: [0.0] * N}))


def test_params_reject_the_internal_pose_segments_field_as_input() -> None:
    # Only pose_segment_<i> may be written; a pose_segments key must not be silently dropped.
    with pytest.raises(ValidationError, match="pose_segments"):
        StandbyParams.model_validate(
            standby_params(pose_segments={0: POSE_0.tolist(), 1: POSE_1.tolist()})
        )


@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_params_require_segment_durations_greater_than_zero(bad: float) -> None:
    with pytest.raises(ValidationError, match=r"segment_durations\[1\] is .*must be > 0"):
        StandbyParams.model_validate(standby_params(segment_durations=[1.0, bad]))


def test_params_require_at_least_one_segment() -> None:
    with pytest.raises(ValidationError, match="segment_durations"):
        StandbyParams.model_validate(
            standby_params(segment_durations=[], pose_segment_0=None, pose_segment_1=None)
        )


@pytest.mark.parametrize("key", ["target_stiffness", "target_damping"])
def test_params_reject_target_gains_of_the_wrong_length(key: str) -> None:
    with pytest.raises(ValidationError, match=f"{key} has 2 values; joints has 4"):
        StandbyParams.model_validate(standby_params(**{key: [1.0, 1.0]}))


@pytest.mark.parametrize("key", ["target_stiffness", "target_damping"])
def test_params_reject_negative_target_gains(key: str) -> None:
    with pytest.raises(ValidationError, match=f"{key} values must be >= 0"):
        StandbyParams.model_validate(standby_params(**{key: [1.0, -1.0, 1.0, 1.0]}))


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
@pytest.mark.parametrize(
    "key", ["target_stiffness", "target_damping", "segment_durations", "pose_segment_1"]
)
def test_params_refuse_non_finite_values(key: str, bad: float) -> None:
    values = list(standby_params()[key])
    values[1] = bad
    with pytest.raises(ValidationError, match="finite"):
        StandbyParams.model_validate(standby_params(**{key: values}))


def test_non_finite_pose_error_maps_back_to_the_pose_segment_key() -> None:
    with pytest.raises(ValidationError) as info:
        StandbyParams.model_validate(standby_params(pose_segment_1=[0.0, float("nan"), 0, 0]))
    (error,) = info.value.errors()
    assert StandbyParams.source_path(error["loc"]) == ("pose_segment_1", 1)


def test_loading_with_a_missing_pose_segment_fails_naming_it(rig: Rig) -> None:
    with pytest.raises(ControllerLoadError, match="pose_segment_1 is missing"):
        rig.manager.load_controller(NAME, TYPE, standby_params(pose_segment_1=None))
