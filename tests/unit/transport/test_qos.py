"""QoS profiles: the two the seed uses, and what a QoS refuses."""

from __future__ import annotations

import dataclasses

import pytest

from bar.transport import Durability, QoS, latched, reliable


def test_reliable_is_volatile_with_the_given_depth() -> None:
    assert reliable(4) == QoS(depth=4, durability=Durability.VOLATILE)
    assert reliable().depth == 10


def test_latched_is_transient_local_keeping_the_last_message() -> None:
    assert latched() == QoS(depth=1, durability=Durability.TRANSIENT_LOCAL)
    assert latched(3).depth == 3


@pytest.mark.parametrize("depth", [0, -1])
def test_depth_below_one_is_refused_with_the_value_named(depth: int) -> None:
    with pytest.raises(ValueError, match=rf"at least 1, got {depth}"):
        QoS(depth=depth)


def test_qos_is_immutable() -> None:
    qos = reliable(4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        qos.depth = 5  # type: ignore[misc]


def test_durability_values_are_the_ros2_names() -> None:
    assert Durability("volatile") is Durability.VOLATILE
    assert Durability("transient_local") is Durability.TRANSIENT_LOCAL
