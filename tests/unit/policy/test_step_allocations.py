"""A policy step after warm-up allocates no numpy array (tracemalloc, not a timer).

What a step may still allocate is a few Python scalars (the episode time, the step
counter): less than one ndarray object (see :mod:`.allocations`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bar.policy.engine import PolicyEngine
from bar.policy.onnx_model import OnnxPolicyModel

from .allocations import EMPTY_ARRAY, peak_above_start
from .policy_files import JOINTS, N, bar_policy, metadata

TERMS: list[dict[str, Any]] = [
    {"name": "base_angular_velocity", "scale": 0.25, "clip": [-3.0, 3.0]},
    {"name": "projected_gravity"},
    {"name": "velocity_command", "params": {"components": ["yaw_rate", "vx"]}},
    {"name": "joint_position"},
    {"name": "joint_velocity", "scale": 0.05},
    {"name": "last_action"},
    {"name": "phase_clock", "params": {"period_s": 0.8}},
]


HISTORY = [dict(t, history=3) if t["name"] in ("projected_gravity", "joint_velocity") else t
           for t in TERMS]


def engine_for(tmp_path: Path, target: list[str], terms: list[dict[str, Any]] = TERMS,
               **meta: Any) -> PolicyEngine:
    m = metadata(observations=terms, **meta)
    obs = sum(t.get("history", 1) * size for t, size in zip(terms, (3, 3, 2, N, N, N, 2),
                                                             strict=True))
    weights = np.random.default_rng(0).normal(0.0, 0.3, (obs, N))
    path = bar_policy(tmp_path / "p.onnx", m, weights=weights)
    return PolicyEngine(m, OnnxPolicyModel(path), target)


@pytest.mark.parametrize("order", ["same order", "permuted"])
@pytest.mark.parametrize("clip", [None, [(-0.3, 0.3)] * N], ids=["no clip", "action clip"])
@pytest.mark.parametrize("terms", [TERMS, HISTORY], ids=["plain", "history"])
def test_a_policy_step_allocates_no_array_after_warm_up(
        tmp_path: Path, order: str, clip: list[tuple[float, float]] | None,
        terms: list[dict[str, Any]]) -> None:
    target = list(JOINTS) if order == "same order" else list(reversed(JOINTS))
    engine = engine_for(tmp_path, target, terms, action_clip=clip)
    assert engine.model.run_bound is not None  # the IOBinding path is the one measured
    q = np.linspace(-0.2, 0.3, N)
    dq = np.linspace(0.5, -0.5, N)
    engine.frame.angular_velocity[:] = [0.1, -0.2, 0.05]

    def step(k: int) -> object:
        engine.set_state(q, dq)
        return engine.step(0.02 * k)

    assert step(0) is not None
    peak = peak_above_start(step, 200)
    assert peak < EMPTY_ARRAY, f"a step allocated {peak} bytes at its peak"
    assert engine.steps == 221 and engine.non_finite == 0


def test_the_measurement_sees_one_temporary_array(tmp_path: Path) -> None:
    """The check above can fail: one array made per step is seen."""
    engine = engine_for(tmp_path, list(JOINTS))
    q = np.zeros(N)

    def step(k: int) -> object:
        engine.set_state(q + 0.0, q)  # one temporary array
        return engine.step(0.02 * k)

    assert peak_above_start(step, 50) >= EMPTY_ARRAY
