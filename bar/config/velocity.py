"""The velocity command's ranges for a robot file: ``joy.velocity_ranges``, else the policy's.

The policy is the one the robot runs: the first bar/RLPolicyController's ``policy`` (the
in-process tier), else ``policy_runner.policy``. Its ``command_ranges`` are the ranges it
was trained on; a component neither gives is slow (:data:`bar.policy.command.DEFAULT_RANGES`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bar.config.load import LoadedConfig
from bar.controllers.rl_policy import RLPolicyParams
from bar.policy.command import resolve_ranges


def policy_file(loaded: LoadedConfig) -> Path | None:
    """The policy whose command ranges the velocity command takes (None: no policy)."""
    base = loaded.path.parent
    for params in loaded.params.values():
        if isinstance(params, RLPolicyParams) and params.policy:
            return params.policy_path(base)
    runner = loaded.config.policy_runner
    if runner is not None and runner.policy:
        path = Path(runner.policy)
        return path if path.is_absolute() else base / path
    return None


def velocity_ranges(loaded: LoadedConfig) -> np.ndarray:
    """(3, 2) [low, high] of vx, vy, yaw rate for ``loaded``'s velocity command."""
    from bar.policy.engine import load_metadata
    from bar.policy.errors import PolicyError

    policy_ranges = None
    path = policy_file(loaded)
    if path is not None:
        try:
            meta = load_metadata(path).metadata
        except PolicyError:  # validate reports it; the controller refuses to configure
            meta = None
        if meta is not None:
            policy_ranges = {k: list(v) for k, v in meta.command_ranges.items()}
    return resolve_ranges(loaded.config.mode_manager.joy.velocity_ranges, policy_ranges)
