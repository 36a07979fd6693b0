"""The simulator's clock: whole physics steps, so time is exact and a replay lands on the same instants."""

from __future__ import annotations

from typing import TYPE_CHECKING

from romeo_sdk.interfaces.clock import Clock

if TYPE_CHECKING:
    from romeo_backend_pybullet.backend import PyBulletHardware


class SimClock(Clock):
    """Integer step count times the physics step: exact, reproducible time."""

    def __init__(self, hw: PyBulletHardware) -> None:
        self._hw = hw

    def now(self) -> float:
        return self._hw.steps * self._hw.dt

    def sleep(self, dt: float) -> None:
        n = round(dt / self._hw.dt)
        if dt > 0 and n == 0:
            n = 1
        self._hw.step(n)
