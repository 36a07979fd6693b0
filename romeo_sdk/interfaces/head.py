"""Head chain driven by joint-position targets."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np

from romeo_sdk.interfaces.joints import JointLimits, JointState


class Head(ABC):
    name: str

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    @abstractmethod
    def limits(self) -> JointLimits: ...

    @abstractmethod
    def set_targets(
        self, targets: Sequence[float] | np.ndarray | Mapping[str, float], speed: float = 0.3
    ) -> np.ndarray:
        """Move to joint targets (rad) at ``speed``, a fraction of each joint's maximum velocity.

        Targets are clamped into the limits; the clamped targets are returned.
        Raises ``CommandError`` (and holds the head) on NaN/inf, a wrong length or
        an unknown joint.
        """

    @abstractmethod
    def state(self) -> JointState: ...
