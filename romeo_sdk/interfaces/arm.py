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
        """Bring every joint to rest; idempotent. Without a braking plan (the profile's accelerations)
        the velocities are zeroed at once; with one, each joint brakes at its acceleration, the rest of
        the ramp run tick by tick inside ``robot.clock.sleep``."""

    @abstractmethod
    def halt(self) -> None:
        """Zero velocity now, whatever the plan: for when no control tick will follow."""

    @property
    def braking(self) -> bool:
        """Whether a stop is still ramping a joint down (never, for a chain without a plan)."""
        return False

    def held_velocities(self) -> np.ndarray:
        """The velocities the backend holds now, as the safety layer last sent them: where a rate-limited
        next command starts from. A chain that keeps no record returns zeros."""
        return np.zeros(len(self.joint_names))

    def expected_positions(self, latency: float) -> np.ndarray:
        """Where the joints will read once what was commanded in the last ``latency`` s shows: the
        reading plus that much of the command (a Smith predictor). A chain that keeps no history of
        its commands returns the reading."""
        return self.positions()
