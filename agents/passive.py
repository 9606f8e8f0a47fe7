"""The passive baseline: the zero action (every actuator held at its nominal geometry)."""

from __future__ import annotations

import numpy as np

from .base import Policy


class PassivePolicy(Policy):
    """Always returns zeros: the paper's passive tethered system."""

    name = "passive"

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], self.action_dim))
