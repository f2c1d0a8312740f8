"""The seam between a policy controller and whatever computes its actions."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray


class Policy(Protocol):
    """Maps an observation vector to an action vector; ``act`` must not allocate per call."""

    observation_dim: int
    action_dim: int

    def reset(self) -> None:
        """Forget any internal state (called on every activation)."""

    def act(self, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        """The action for ``observation`` (the returned array may be reused next call)."""


class ConstantHoldPolicy:
    """The seed's placeholder: always the zero action, so the robot holds ``q_default``."""

    def __init__(self, action_dim: int) -> None:
        self.observation_dim = 0
        self.action_dim = action_dim
        self._action = np.zeros(action_dim)

    def reset(self) -> None:
        """Nothing to forget."""

    def act(self, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        """Zeros."""
        return self._action
