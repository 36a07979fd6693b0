"""Velocity-controlled kinematic chain."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np

from romeo_sdk.interfaces.joints import JointLimits, JointState

VelocityCommand = Sequence[float] | np.ndarray | Mapping[str, float]


class ArmChain(ABC):
    """A chain driven by joint velocities, as a whole-body controller needs it."""

    name: str

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    @abstractmethod
    def limits(self) -> JointLimits:
        """The limits the safety layer enforces (URDF limits less the profile's margins)."""

    @abstractmethod
    def state(self) -> JointState: ...

    def positions(self) -> np.ndarray:
        return self.state().position

    def velocities(self) -> np.ndarray:
        return self.state().velocity

    @abstractmethod
    def command_velocities(self, velocities: VelocityCommand) -> np.ndarray:
        """Command joint velocities (rad/s), held until the next command or the watchdog.

        Accepts one value per joint in ``joint_names`` order, or a mapping of a
        subset of joints (the others get 0). Returns the velocities actually
        applied after the safety layer's clamping. Raises ``CommandError`` (and
        stops the chain) on NaN/inf, a wrong length or an unknown joint.
        """

    @abstractmethod
    def stop(self) -> None:
        """Zero velocity now; idempotent."""

    def expected_positions(self, latency: float) -> np.ndarray:
        """Where the joints will read once what was commanded in the last ``latency`` s shows: the
        reading plus that much of the command (a Smith predictor). A chain that keeps no history of
        its commands returns the reading."""
        return self.positions()
