"""Safe velocity-controlled chain: validation, limits and watchdog between app and backend."""

from __future__ import annotations

import numpy as np

from romeo_sdk.control.safety import Watchdog, limit_velocity, to_vector
from romeo_sdk.errors import CommandError
from romeo_sdk.hardware import Hardware
from romeo_sdk.interfaces.arm import ArmChain, VelocityCommand
from romeo_sdk.interfaces.joints import JointLimits, JointState
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import ArmSpec, ControlSpec


def margined_limits(model: KinematicModel, names: tuple[str, ...], c: ControlSpec) -> JointLimits:
    lo, hi, vel = model.limits(names)
    return JointLimits(names, lo + c.position_margin, hi - c.position_margin, vel * c.velocity_scale)


class SafeArm(ArmChain):
    """The arm chain plus its whole-body joints (for ROMEO: right arm + TrunkYaw)."""

    def __init__(self, spec: ArmSpec, hw: Hardware, model: KinematicModel, control: ControlSpec):
        self.name = spec.name
        self.spec = spec
        self._hw = hw
        self._names = (*spec.joints, *spec.whole_body_joints)
        self._limits = margined_limits(model, self._names, control)
        self._dt = control.tick
        self._watchdog = Watchdog(control.watchdog_timeout)
        self._held = np.zeros(len(self._names))  # velocity the backend is holding now
        self._requested = np.zeros(len(self._names))

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def limits(self) -> JointLimits:
        return self._limits

    def state(self) -> JointState:
        return self._hw.read_joints(self._names)

    def command_velocities(self, velocities: VelocityCommand) -> np.ndarray:
        try:
            v = to_vector(velocities, self._names, f"{self.name}.command_velocities")
        except CommandError:
            self.stop()
            raise
        self._requested = v
        self._watchdog.feed(self._hw.clock.now())
        return self._apply(self.state().position)

    def stop(self) -> None:
        self._requested = np.zeros(len(self._names))
        self._watchdog.disarm()
        self._held = np.zeros(len(self._names))
        self._hw.command_velocities(self._names, self._held)

    def on_tick(self, now: float) -> None:
        """Runs every control tick: re-limit the held command near limits, watchdog."""
        if self._watchdog.expired(now):
            self.stop()
            return
        if np.any(self._requested != 0.0):
            self._apply(self.state().position)

    def _apply(self, q: np.ndarray) -> np.ndarray:
        v = limit_velocity(self._requested, q, self._limits, self._dt)
        if not np.array_equal(v, self._held):
            self._held = v
            self._hw.command_velocities(self._names, v)
        return v.copy()
