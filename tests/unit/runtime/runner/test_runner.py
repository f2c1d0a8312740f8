"""PolicyRunner and PianoPolicyRunner on an in-process bus, with bar_lite's robot file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from policy.policy_files import linear, save
from policy.test_song import midi_file

from bar.config import LoadedConfig
from bar.config.policy_runner import runner_target
from bar.msgs import ControlMode, Header, JointState, MITCommand
from bar.policy.errors import PolicyError
from bar.policy.metadata import METADATA_KEY, PolicyMetadata
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.runtime.runner import PolicyRunner, make_runner
from bar.runtime.runner.piano import PianoPolicyRunner
from bar.transport import Bus
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[4]
COMMAND = "/remote_policy_controller/command"


@pytest.fixture(scope="module")
def loaded() -> LoadedConfig:
    report = validate_path(ROOT / "configs" / "bar_lite.yaml")
    assert report.loaded is not None, report.problems
    return report.loaded


def joint_names(loaded: LoadedConfig) -> list[str]:
    return loaded.robot.joint_names


def state(loaded: LoadedConfig, stamp: float, q: Any = None) -> JointState:
    n = len(joint_names(loaded))
    position = np.zeros(n) if q is None else np.asarray(q, dtype=float)
    return JointState(Header(stamp), joint_names(loaded), position, np.zeros(n), np.zeros(n))


def commands(bus: Bus) -> list[MITCommand]:
    out: list[MITCommand] = []
    bus.subscribe(COMMAND, out.append)
    return out


def demo_meta(loaded: LoadedConfig, **overrides: Any) -> PolicyMetadata:
    from bar.policy.engine import load_metadata

    meta = load_metadata(ROOT / "configs" / "policies" / "demo_arm_swing.onnx").metadata
    assert meta is not None
    return PolicyMetadata.model_validate({**meta.model_dump(), **overrides})


def policy_file(tmp_path: Path, meta: PolicyMetadata, obs_dim: int, bias: float = 0.0) -> Path:
    n = len(meta.joint_names)
    return save(linear(np.zeros((obs_dim, n)), np.full(n, bias), {METADATA_KEY: meta.to_json()}),
                tmp_path / "p.onnx")


def test_steps_every_policy_dt_on_the_stacks_stamps(loaded: LoadedConfig) -> None:
    bus = Bus()
    out = commands(bus)
    runner = make_runner(loaded, bus)
    pub = bus.publisher("/lite/joint_states")
    for k in range(25):
        pub.publish(state(loaded, 0.002 * k))
    assert [round(c.header.stamp, 6) for c in out] == [0.0, 0.02, 0.04]
    c = out[0]
    assert c.joint_names == loaded.params["remote_policy_controller"].joints  # type: ignore[attr-defined]
    np.testing.assert_allclose(c.stiffness, runner.metadata.stiffness)  # same order here
    assert runner.stats.steps == 3 and runner.stats.episodes == 1


def test_publishes_in_the_controllers_order_whatever_the_states_order(
    loaded: LoadedConfig,
) -> None:
    bus = Bus()
    out = commands(bus)
    make_runner(loaded, bus)
    names = joint_names(loaded)
    reordered = JointState(Header(0.0), names[::-1], np.zeros(len(names)), np.zeros(len(names)),
                           np.zeros(len(names)))
    bus.publisher("/lite/joint_states").publish(reordered)
    assert out[0].joint_names == names


def test_bad_states_are_skipped_and_counted(loaded: LoadedConfig) -> None:
    bus = Bus()
    out = commands(bus)
    runner = make_runner(loaded, bus)
    pub = bus.publisher("/lite/joint_states")
    short = state(loaded, 0.0)
    short.name = short.name[:-1]
    pub.publish(short)
    q = np.zeros(len(joint_names(loaded)))
    q[3] = np.nan
    pub.publish(state(loaded, 0.002, q))
    assert out == []
    assert sum(runner.stats.skipped.values()) == 2
    pub.publish(state(loaded, 0.004))
    assert len(out) == 1  # the next good state is acted on


def test_a_non_finite_action_is_never_published(loaded: LoadedConfig, tmp_path: Path) -> None:
    meta = demo_meta(loaded)
    bus = Bus()
    out = commands(bus)
    runner = make_runner(loaded, bus, policy_file(tmp_path, meta, 48, bias=float("nan")))
    for k in range(30):
        bus.publisher("/lite/joint_states").publish(state(loaded, 0.002 * k))
    assert out == []
    assert runner.stats.skipped["the policy returned a non-finite action; not published"] == 3


def test_a_policy_slower_than_the_staleness_window_is_refused(
    loaded: LoadedConfig, tmp_path: Path
) -> None:
    path = policy_file(tmp_path, demo_meta(loaded, policy_dt=0.2), 48)
    with pytest.raises(PolicyError, match="every command would go stale"):
        make_runner(loaded, Bus(), path)


def test_a_policy_for_other_joints_is_refused(loaded: LoadedConfig, tmp_path: Path) -> None:
    meta = demo_meta(loaded)
    names = list(meta.joint_names)
    names[0] = "left_hip_pich"
    path = policy_file(tmp_path, demo_meta(loaded, joint_names=names), 48)
    with pytest.raises(PolicyError, match="'left_hip_pich', which is not a joint of the robot; "
                                          "did you mean 'left_hip_pitch'"):
        make_runner(loaded, Bus(), path)


def test_a_new_episode_when_the_controller_becomes_active_or_stamps_go_back(
    loaded: LoadedConfig,
) -> None:
    bus = Bus()
    runner = make_runner(loaded, bus)
    pub = bus.publisher("/lite/joint_states")
    mode = bus.publisher("/control_mode")
    pub.publish(state(loaded, 1.0))
    mode.publish(ControlMode(Header(1.01), "remote", "remote_policy_controller"))
    pub.publish(state(loaded, 1.02))
    mode.publish(ControlMode(Header(1.03), "remote", "remote_policy_controller"))  # still on
    pub.publish(state(loaded, 1.04))
    pub.publish(state(loaded, 0.0))  # the stack restarted
    assert runner.stats.episodes == 3


def test_piano_runner_scores_key_presses(loaded: LoadedConfig, tmp_path: Path) -> None:
    song_path = midi_file(tmp_path / "song.mid")  # C4 for 0.5 s, then C4+E4 for 0.5 s
    meta = demo_meta(loaded, observations=[
        {"name": "song_goal", "params": {"first_note": 60, "keys": 8, "lookahead": 1}}])
    path = policy_file(tmp_path, meta, 16)
    spec = PolicyRunnerSpec.model_validate({
        "type": "bar/PianoPolicyRunner",
        "inputs": {"song": {"midi": str(song_path), "first_note": 60, "keys": 8}},
    })
    bus = Bus()
    runner = PianoPolicyRunner(runner_target(loaded, spec), spec, path, bus)
    assert runner.summary()["key_press"] is None  # nothing known about the keys yet
    keys = bus.publisher("/piano/key_states")
    pub = bus.publisher("/lite/joint_states")
    # The robot holds C4 down the whole time: right for 0.5 s, misses E4 for the next 0.5 s.
    keys.publish(JointState(Header(0.0), ["key_60", "key_64"], np.array([1.0, 0.0]),
                            np.zeros(2), np.zeros(2)))
    for k in range(0, 500, 10):
        pub.publish(state(loaded, 0.002 * k))
    t = runner.tracker
    assert t.steps == 50
    assert (t.true_positives, t.false_positives, t.false_negatives) == (50, 0, 25)
    assert t.precision == 1.0 and t.recall == pytest.approx(50 / 75)
    assert "precision 1.000, recall 0.667" in runner.scores_line()


def test_piano_runner_needs_a_song(loaded: LoadedConfig, tmp_path: Path) -> None:
    spec = PolicyRunnerSpec(type="bar/PianoPolicyRunner")
    with pytest.raises(PolicyError, match="needs a song"):
        PianoPolicyRunner(runner_target(loaded, spec), spec,
                          ROOT / "configs/policies/demo_arm_swing.onnx", Bus())


def test_runner_type_comes_from_the_spec() -> None:
    from bar.runtime.runner import runner_class

    assert runner_class("bar/PolicyRunner") is PolicyRunner
    assert runner_class("bar/PianoPolicyRunner") is PianoPolicyRunner


@pytest.mark.parametrize("announcement_first", [True, False])
def test_the_step_after_activation_is_answered_whichever_topic_arrives_first(
    loaded: LoadedConfig, announcement_first: bool,
) -> None:
    bus = Bus()
    runner = make_runner(loaded, bus)
    out = commands(bus)
    pub = bus.publisher("/lite/joint_states")
    mode = bus.publisher("/control_mode")
    mode.publish(ControlMode(Header(1.0), "standby", "standby_controller"))
    pub.publish(state(loaded, 1.0))  # idle: the controller is not active
    active = ControlMode(Header(1.02), "remote", "remote_policy_controller")
    if announcement_first:
        mode.publish(active)
        pub.publish(state(loaded, 1.02))
    else:  # Zenoh delivered the state first; the stack had published the announcement first
        pub.publish(state(loaded, 1.02))
        mode.publish(active)
    assert [c.header.stamp for c in out] == [1.02]
    mode.publish(ControlMode(Header(1.04), "remote", "remote_policy_controller"))
    assert len(out) == 1  # the announcement repeated: no second answer to the same state
    runner.close()


def test_an_announcement_stamped_after_the_idle_state_does_not_answer_it(
    loaded: LoadedConfig,
) -> None:
    bus = Bus()
    runner = make_runner(loaded, bus)
    out = commands(bus)
    bus.publisher("/control_mode").publish(ControlMode(Header(1.0), "standby", "x"))
    bus.publisher("/lite/joint_states").publish(state(loaded, 1.0))
    bus.publisher("/control_mode").publish(
        ControlMode(Header(1.006), "remote", "remote_policy_controller"))
    assert out == []  # switched mid-step: the runner answers from the next step on
    runner.close()


def test_a_repeated_state_of_the_step_answered_gets_the_cached_answer_again(
        loaded: LoadedConfig) -> None:
    bus = Bus()
    out = commands(bus)
    runner = make_runner(loaded, bus)
    pub = bus.publisher("/lite/joint_states")
    first = state(loaded, 0.02, np.full(len(joint_names(loaded)), 0.1))
    pub.publish(first)
    pub.publish(first)  # bar sim's lockstep sent it again: its answer was late
    pub.publish(state(loaded, 0.022))  # the same step, a later state: nothing
    assert len(out) == 2 and out[1] is out[0]  # the very same command, not a second step
    assert runner.stats.steps == 1 and runner.stats.repeats == 1


def test_a_repeated_state_whose_first_copy_was_lost_is_just_that_step(
        loaded: LoadedConfig) -> None:
    bus = Bus()
    out = commands(bus)
    runner = make_runner(loaded, bus)
    pub = bus.publisher("/lite/joint_states")
    pub.publish(state(loaded, 0.018))
    pub.publish(state(loaded, 0.02))  # the copy that arrives; the first went missing
    assert [round(c.header.stamp, 6) for c in out] == [0.018, 0.02]
    assert runner.stats.steps == 2 and runner.stats.repeats == 0


def test_a_repeated_state_while_inactive_is_not_answered(loaded: LoadedConfig) -> None:
    bus = Bus()
    out = commands(bus)
    runner = make_runner(loaded, bus)
    pub = bus.publisher("/lite/joint_states")
    pub.publish(state(loaded, 0.02))
    bus.publisher("/control_mode").publish(
        ControlMode(Header(0.021), "damping", "damping_controller", 0.0, "", ""))
    pub.publish(state(loaded, 0.02))
    assert len(out) == 1 and runner.stats.repeats == 0
