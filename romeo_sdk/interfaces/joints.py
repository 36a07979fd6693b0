"""Joint-space data shared by every part."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, in the order of ``names``: rad and rad/s."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray

    def __len__(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class JointState:
    """Measured joint positions (rad) and velocities (rad/s) at ``stamp`` (backend clock)."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    stamp: float
