"""The one-pass packer (a packed frame) and IOBinding give what the term-by-term path gives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bar.policy import register_term
from bar.policy.engine import PolicyEngine
from bar.policy.errors import PolicyError
from bar.policy.metadata import ObservationTermSpec
from bar.policy.observation import FRAME_FIELDS, ObservationPacker, packed_frame
from bar.policy.onnx_model import OnnxPolicyModel
from bar.policy.terms import Frame, JointVelocity, TermContext

from .policy_files import JOINTS, N, bar_policy, metadata

DEFAULT = np.array([0.1, -0.6, 0.25, 1.2])
SPECS: list[dict[str, object]] = [
    {"name": "base_angular_velocity", "scale": 0.25, "clip": [-0.3, 0.3]},
    {"name": "projected_gravity", "history": 2},
    {"name": "velocity_command", "params": {"components": ["yaw_rate", "vx"]}},
    {"name": "joint_position", "scale": [1.0, 2.0, 3.0, 4.0]},
    {"name": "joint_velocity", "scale": 0.05, "history": 3},
    {"name": "last_action", "clip": [-0.5, 0.5]},
    {"name": "base_linear_velocity"},
    {"name": "phase_clock", "params": {"period_s": 0.8}},
]


class DoubledVelocity(JointVelocity):
    """A subclass of a copying term that computes something else: it must be called."""

    def compute(self, frame: Frame, out: np.ndarray) -> None:
        out[:] = 2.0 * frame.velocity


def packers(specs: list[dict[str, object]]) -> tuple[ObservationPacker, ObservationPacker]:
    parsed = [ObservationTermSpec.model_validate(s) for s in specs]
    ctx = TermContext(JOINTS, DEFAULT, 0.02)
    return ObservationPacker(parsed, ctx), ObservationPacker(parsed, ctx)


@pytest.mark.parametrize("specs", [SPECS, [s for s in SPECS if "history" not in s]],
                         ids=["with history", "plain"])
def test_a_packed_frame_packs_the_same_vector_as_term_by_term(
        specs: list[dict[str, object]]) -> None:
    fast, slow = packers(specs)
    frame, data = packed_frame(N)
    fast.bind_frame(frame, data)
    rng = np.random.default_rng(3)
    for step in range(6):
        for name in FRAME_FIELDS:
            getattr(frame, name)[:] = rng.normal(0.0, 0.6, getattr(frame, name).size)
        frame.time = 0.02 * step
        plain = Frame(**{name: getattr(frame, name).copy() for name in FRAME_FIELDS},
                      time=frame.time)
        expected = slow.pack(plain).copy()
        np.testing.assert_allclose(fast.pack(frame), expected, rtol=1e-6, atol=1e-7)
    fast.reset()
    slow.reset()
    np.testing.assert_allclose(fast.pack(frame), slow.pack(plain), rtol=1e-6, atol=1e-7)


def test_a_subclass_of_a_copying_term_is_computed_not_gathered() -> None:
    register_term("test_doubled_velocity", DoubledVelocity)
    spec = ObservationTermSpec.model_validate({"name": "test_doubled_velocity"})
    packer = ObservationPacker([spec], TermContext(JOINTS, DEFAULT, 0.02))
    frame, data = packed_frame(N)
    packer.bind_frame(frame, data)
    frame.velocity[:] = [1.0, 2.0, 3.0, 4.0]
    np.testing.assert_allclose(packer.pack(frame)[0], [2.0, 4.0, 6.0, 8.0])


def test_a_frame_whose_array_is_not_a_view_of_the_buffer_is_refused() -> None:
    packer, _ = packers(SPECS)
    frame, data = packed_frame(N)
    frame.velocity = np.zeros(N)
    with pytest.raises(PolicyError, match=r"frame\.velocity is not a view"):
        packer.bind_frame(frame, data)


def test_a_frame_other_than_the_bound_one_is_packed_term_by_term() -> None:
    fast, slow = packers(SPECS)
    frame, data = packed_frame(N)
    fast.bind_frame(frame, data)
    other = Frame.zeros(N)
    other.velocity[:] = [1.0, -1.0, 0.5, 0.0]
    np.testing.assert_allclose(fast.pack(other), slow.pack(other))


def test_iobinding_run_gives_what_session_run_gives(tmp_path: Path) -> None:
    meta = metadata()
    path = bar_policy(tmp_path / "p.onnx", meta)
    engine = PolicyEngine(meta, OnnxPolicyModel(path), JOINTS)
    model = engine.model
    assert model.run_bound is not None  # the fast path is the one measured here
    bound = model.bound_action
    for offset in ([0.4, -0.2, 0.1, 0.3], [-0.1, 0.5, 0.0, -0.3], [0.0, 0.0, 0.2, 0.0]):
        # Bound once: each run reads the packer's buffer as it is now, writes the same output.
        engine.frame.position[:] = np.add(meta.default_joint_position, offset)
        engine.packer.pack(engine.frame)
        expected = model.session.run([model.output_name], model._feed)[0].reshape(-1)
        got = model.run()
        assert got is bound
        np.testing.assert_allclose(got, expected)
        assert np.any(expected != 0.0)


def test_history_blocks_hold_the_last_steps_oldest_first_as_a_plain_packer_saw_them() -> None:
    """Checked against a reference built from a history-free packer's vectors, step by step."""
    with_history = [ObservationTermSpec.model_validate(s) for s in SPECS]
    plain = [s.model_copy(update={"history": 1}) for s in with_history]
    ctx = TermContext(JOINTS, DEFAULT, 0.02)
    packer, current = ObservationPacker(with_history, ctx), ObservationPacker(plain, ctx)
    frame, data = packed_frame(N)
    packer.bind_frame(frame, data)
    assert any(h > 1 for _, _, h in packer.labels)
    rng = np.random.default_rng(5)
    seen: list[np.ndarray] = []
    for step in range(5):
        for name in FRAME_FIELDS:
            getattr(frame, name)[:] = rng.normal(0.0, 0.6, getattr(frame, name).size)
        frame.time = 0.02 * step
        seen.append(current.pack(frame)[0].copy())
        expected, start = [], 0
        for _, size, history in packer.labels:
            last = [seen[max(0, len(seen) - history + j)] for j in range(history)]
            expected += [v[start:start + size] for v in last]
            start += size
        got = packer.pack(frame)[0]
        np.testing.assert_allclose(got, np.concatenate(expected), rtol=1e-6, atol=1e-7)
