"""Hand part: aperture commands checked and clamped, state from the backend."""

from __future__ import annotations

import math

from romeo_sdk.errors import CommandError
from romeo_sdk.hardware import Hardware
from romeo_sdk.interfaces.gripper import Gripper
from romeo_sdk.profiles.profile import GripperSpec


class SafeGripper(Gripper):
    def __init__(self, spec: GripperSpec, hw: Hardware) -> None:
        self.name = spec.name
        self.spec = spec
        self._hw = hw
        self._target = self._hw.read_hand(spec.joint)

    def set_aperture(self, fraction: float, speed: float = 1.0) -> None:
        try:
            f, s = float(fraction), float(speed)
        except (TypeError, ValueError):
            raise CommandError(f"{self.name}.set_aperture: not a number: {fraction!r}, {speed!r}") from None
        if not (math.isfinite(f) and math.isfinite(s)):
            raise CommandError(f"{self.name}.set_aperture: non-finite value; the hand keeps its aperture")
        if s <= 0:
            raise CommandError(f"{self.name}.set_aperture: speed must be > 0, got {s}")
        self._target = min(max(f, 0.0), 1.0)
        self._hw.command_hand(self.spec.joint, self._target, min(s, 1.0) * self.spec.speed)

    def aperture(self) -> float:
        return self._hw.read_hand(self.spec.joint)

    def target(self) -> float:
        return self._target

    def is_holding(self) -> bool:
        return self._hw.hand_holding(self.spec.joint)
