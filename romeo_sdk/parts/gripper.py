"""Hand part: aperture commands checked and clamped, state from the backend."""

from __future__ import annotations

from romeo_sdk.control.safety import real_number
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
        what = f"{self.name}.set_aperture"
        try:
            f = real_number(fraction, f"{what}: fraction")
            s = real_number(speed, f"{what}: speed")
        except CommandError as e:
            raise CommandError(f"{e}; the hand keeps its aperture") from None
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
