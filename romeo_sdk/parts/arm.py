"""Safe velocity-controlled chain: validation, limits and watchdog between app and backend."""

from __future__ import annotations

from collections import deque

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
    acc = np.array([c.acceleration_of(n) for n in names])
    return JointLimits(names, lo + c.position_margin, hi - c.position_margin, vel * c.velocity_scale,
                       acc if np.any(acc > 0.0) else None)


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
        # (clock time, velocity held from then on), as far back as the backend's latency reaches
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._latency = hw.command_latency
        # a braking plan's steps are counted per instant of the clock: every command at the instant of the
        # last change (the tick's re-limit, then the app's command) starts from the velocity held before
        # that change, so two calls are never two steps; a later one may change it by the acceleration
        # times the time since the last change (at most a tick)
        self._instant = -np.inf  # clock time of the last change of the held velocities
        self._anchor = (self._held.copy(), control.tick)  # (held before it, the step it was allowed)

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
        return self._apply(self._planning_positions())

    def stop(self) -> None:
        # a braking plan ramps down as it ramps up: a heavy joint stopped dead from speed flings the light
        # ones beyond it (and past their limits); ``on_tick`` runs the rest of the ramp
        if self._limits.acceleration is None:
            self.halt()
            return
        self._requested = np.zeros(len(self._names))
        self._watchdog.disarm()
        self._apply(self._planning_positions())

    def halt(self) -> None:
        self._requested = np.zeros(len(self._names))
        self._watchdog.disarm()
        self._hold(np.zeros(len(self._names)))
        self._hw.command_velocities(self._names, self._held)

    @property
    def braking(self) -> bool:
        return bool(np.any(self._held != 0.0)) and not np.any(self._requested != 0.0)

    def braking_time(self) -> float:
        """The longest a stop from the allowed speeds takes under the plan (0 without one)."""
        a = self._limits.acceleration
        if a is None:
            return 0.0
        return float(np.max(np.where(a > 0.0, self._limits.velocity / np.where(a > 0.0, a, 1.0), 0.0)))

    def expected_positions(self, latency: float) -> np.ndarray:
        q = self.state().position
        if latency <= 0.0 or not self._history:
            return q
        now = self._hw.clock.now()
        since = now - latency
        ends = [*(t for t, _ in self._history), now][1:]
        for (t, v), end in zip(self._history, ends, strict=True):
            overlap = min(end, now) - max(t, since)
            if overlap > 0.0:
                q = q + v * overlap
        return q

    def _hold(self, v: np.ndarray) -> None:
        """The backend holds ``v`` from now on; the history keeps what the latency may still hide."""
        now = self._hw.clock.now()
        if now != self._instant:
            self._anchor, self._instant = self._step_start(now), now
        self._held = v
        if self._latency <= 0.0:
            return
        self._history.append((now, v.copy()))
        while len(self._history) > 1 and self._history[1][0] <= now - self._latency:
            self._history.popleft()

    def on_tick(self, now: float) -> None:
        """Runs every control tick: re-limit the held command near limits, watchdog."""
        if self._watchdog.expired(now):
            self.stop()
            return
        # a joint still braking toward its request (or a held command near a limit) is re-limited each tick
        if np.any(self._requested != 0.0) or np.any(self._held != self._requested):
            self._apply(self._planning_positions())

    def _planning_positions(self) -> np.ndarray:
        """Where a braking plan starts from: where the joints will be once the commands in flight have run
        (the reading itself on a robot without latency, or without a plan)."""
        if self._limits.acceleration is None or self._latency <= 0.0:
            return self.state().position
        return self.expected_positions(self._latency)

    def held_velocities(self) -> np.ndarray:
        """Where the next command's acceleration step starts from: the velocities held before this instant."""
        return self._step_start(self._hw.clock.now())[0].copy()

    def _step_start(self, now: float) -> tuple[np.ndarray, float]:
        if now == self._instant:
            return self._anchor
        return self._held, min(now - self._instant, self._dt)

    def _apply(self, q: np.ndarray) -> np.ndarray:
        if self._limits.acceleration is None:
            v = limit_velocity(self._requested, q, self._limits, self._dt)
        else:
            v0, step_dt = self._step_start(self._hw.clock.now())
            v = limit_velocity(self._requested, q, self._limits, self._dt, v0, step_dt)
        if not np.array_equal(v, self._held):
            self._hold(v)
            self._hw.command_velocities(self._names, v)
        return v.copy()
