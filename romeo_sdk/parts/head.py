"""Head part: position targets clamped into the limits, speed as a fraction."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from romeo_sdk.control.safety import clamp_positions, real_number, to_vector
from romeo_sdk.errors import CommandError
from romeo_sdk.hardware import Hardware
from romeo_sdk.interfaces.head import Head
from romeo_sdk.interfaces.joints import JointLimits, JointState
from romeo_sdk.model import KinematicModel
from romeo_sdk.parts.arm import margined_limits
from romeo_sdk.profiles.profile import ControlSpec, HeadSpec


class SafeHead(Head):
    def __init__(self, spec: HeadSpec, hw: Hardware, model: KinematicModel, control: ControlSpec):
        self.name = spec.name
        self._hw = hw
        self._names = spec.joints
        self._limits = margined_limits(model, self._names, control)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def limits(self) -> JointLimits:
        return self._limits

    def state(self) -> JointState:
        return self._hw.read_joints(self._names)

    def set_targets(
        self, targets: Sequence[float] | np.ndarray | Mapping[str, float], speed: float = 0.3
    ) -> np.ndarray:
        what = f"{self.name}.set_targets"
        try:
            if isinstance(targets, Mapping):
                current = dict(zip(self._names, self.state().position, strict=True))
                to_vector(targets, self._names, what)  # validates names and values
                targets = {**current, **targets}
            q = to_vector(targets, self._names, what)
            fraction = real_number(speed, f"{what}: speed")
            if not 0.0 < fraction <= 1.0:
                raise CommandError(f"{what}: speed must be a fraction in (0, 1], got {speed}")
        except CommandError:
            self.hold()
            raise
        q = clamp_positions(q, self._limits)
        self._hw.command_positions(self._names, q, self._limits.velocity * fraction)
        return q

    def hold(self) -> None:
        q = self.state().position
        self._hw.command_positions(self._names, q, self._limits.velocity * 0.1)
