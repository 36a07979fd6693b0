"""Joint-space data shared by every part."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, in the order of ``names``: rad, rad/s and rad/s^2.

    ``acceleration`` is what the robot's servos can be trusted to brake at
    (``None``: not known, no braking plan).
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class JointState:
    """Measured joint positions (rad) and velocities (rad/s) at ``stamp`` (backend clock)."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    stamp: float
