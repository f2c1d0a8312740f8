"""Observation terms: declared order, scale, clip, history; the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bar.policy import ObservationTerm, register_term
from bar.policy.errors import PolicyError
from bar.policy.metadata import ObservationTermSpec
from bar.policy.observation import ObservationPacker
from bar.policy.terms import Frame, TermContext, known_terms, term_class

from .policy_files import JOINTS, N

DEFAULT = np.array([0.1, -0.6, 0.25, 1.2])


def context() -> TermContext:
    return TermContext(JOINTS, DEFAULT, 0.02)


def pack(specs: list[dict[str, object]], frame: Frame) -> np.ndarray:
    packer = ObservationPacker([ObservationTermSpec.model_validate(s) for s in specs], context())
    return packer.pack(frame)[0].astype(float)


def frame(**values: object) -> Frame:
    f = Frame.zeros(N)
    for key, value in values.items():
        setattr(f, key, value if isinstance(value, float) else np.asarray(value, dtype=float))
    return f


def test_terms_are_packed_in_the_declared_order() -> None:
    f = frame(position=DEFAULT + np.array([0.1, 0.2, 0.3, 0.4]), velocity=[1, 2, 3, 4],
              last_action=[-1, -2, -3, -4], velocity_command=[0.5, 0.0, 0.2],
              angular_velocity=[0.1, 0.2, 0.3])
    out = pack([{"name": "velocity_command"}, {"name": "joint_velocity"},
                {"name": "joint_position"}, {"name": "last_action"},
                {"name": "base_angular_velocity"}], f)
    np.testing.assert_allclose(out, [0.5, 0, 0.2, 1, 2, 3, 4, 0.1, 0.2, 0.3, 0.4,
                                     -1, -2, -3, -4, 0.1, 0.2, 0.3], atol=1e-6)


def test_clip_then_scale_per_term() -> None:
    f = frame(velocity=[1.0, -5.0, 2.0, 0.5])
    out = pack([{"name": "joint_velocity", "clip": 1.5, "scale": 0.1},
                {"name": "velocity_command", "scale": [1.0, 2.0, 3.0]}],
               frame(velocity=f.velocity, velocity_command=[1.0, 1.0, 1.0]))
    np.testing.assert_allclose(out, [0.1, -0.15, 0.15, 0.05, 1, 2, 3], atol=1e-6)


def test_history_is_oldest_first_and_refills_after_reset() -> None:
    spec = ObservationTermSpec(name="velocity_command", history=3)
    packer = ObservationPacker([spec, ObservationTermSpec(name="phase_clock")], context())
    f = Frame.zeros(N)
    outs = []
    for k in range(3):
        f.velocity_command[:] = [k + 1, 0, 0]
        outs.append(packer.pack(f)[0, [0, 3, 6]].tolist())
    assert outs == [[1, 1, 1], [1, 1, 2], [1, 2, 3]]
    packer.reset()
    f.velocity_command[:] = [9, 0, 0]
    assert packer.pack(f)[0, [0, 3, 6]].tolist() == [9, 9, 9]
    assert packer.dim == 3 * 3 + 2


def test_projected_gravity_upright_and_tilted() -> None:
    assert pack([{"name": "projected_gravity"}], Frame.zeros(N)).tolist() == [0, 0, -1]
    half = math.pi / 4  # 90° about x: the world's down is the base's +y... or -y
    tilted = frame(orientation=[math.cos(half), math.sin(half), 0.0, 0.0])
    np.testing.assert_allclose(pack([{"name": "projected_gravity"}], tilted), [0, -1, 0],
                               atol=1e-6)


def test_phase_clock_period() -> None:
    out = pack([{"name": "phase_clock", "params": {"period_s": 2.0}}], frame(time=0.5))
    np.testing.assert_allclose(out, [1.0, 0.0], atol=1e-6)


def test_a_declared_size_that_the_term_does_not_compute_is_refused() -> None:
    with pytest.raises(PolicyError, match="declares size 5; it computes 4"):
        pack([{"name": "joint_position", "size": 5}], Frame.zeros(N))


def test_a_per_value_scale_of_the_wrong_length_is_refused() -> None:
    with pytest.raises(PolicyError, match="scale has 2 values; the term has 3"):
        pack([{"name": "velocity_command", "scale": [1.0, 2.0]}], Frame.zeros(N))


def test_unknown_term_lists_the_known_ones_and_suggests() -> None:
    with pytest.raises(PolicyError, match=r"unknown observation term 'joint_positon'; did you "
                                          r"mean 'joint_position'\?.*register_term"):
        term_class("joint_positon")


class BaseHeight(ObservationTerm):
    name = "test_base_height"
    size = 1

    def compute(self, frame: Frame, out: np.ndarray) -> None:
        out[0] = 0.75 + self.param("offset", 0.0)


def test_a_user_term_is_added_without_editing_bar() -> None:
    register_term("test_base_height", BaseHeight)
    assert "test_base_height" in known_terms()
    out = pack([{"name": "test_base_height", "params": {"offset": 0.05}},
                {"name": "velocity_command"}], frame(velocity_command=[1.0, 2.0, 3.0]))
    np.testing.assert_allclose(out, [0.8, 1, 2, 3], atol=1e-6)


def test_builtin_terms_cannot_be_replaced() -> None:
    with pytest.raises(PolicyError, match="built into bar"):
        register_term("joint_position", BaseHeight)
