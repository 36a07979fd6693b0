"""The simulator's clock: whole physics steps, so time is exact and a replay lands on the same instants."""

from __future__ import annotations

from typing import Protocol

from romeo_sdk.interfaces.clock import Clock


class Stepped(Protocol):
    """What the clock needs of the simulation: typed here so the clock does not import the hardware that owns it."""

    steps: int
    dt: float

    def step(self, n: int) -> None: ...


class SimClock(Clock):
    """Integer step count times the physics step: exact, reproducible time."""

    def __init__(self, hw: Stepped) -> None:
        self._hw = hw

    def now(self) -> float:
        return self._hw.steps * self._hw.dt

    def sleep(self, dt: float) -> None:
        n = round(dt / self._hw.dt)
        if dt > 0 and n == 0:
            n = 1
        self._hw.step(n)
