"""The replay clock: the recording's time, advanced by the app's own sleeps."""

from __future__ import annotations

import time

from romeo_sdk.interfaces.clock import Clock


class ReplayClock(Clock):
    """Lands on the recorded instants.

    A recording from a lock-step simulator keeps its clock step: time is then an
    integer count of steps times that step, computed as the simulator computed
    it, so every instant the app asks about is the float it was when recorded.
    Otherwise time is the sum of the sleeps. ``speed`` > 0 paces the replay at
    that many times real time (0 runs as fast as the app computes).
    """

    def __init__(self, step: float | None, speed: float = 0.0) -> None:
        self.step = step
        self.speed = speed
        self.steps = 0
        self._t = 0.0
        self._wall0 = time.perf_counter()

    def start_at(self, t: float) -> None:
        """Where the recording starts (a simulator may have settled before its first message)."""
        if self.step:
            self.steps = round(t / self.step)
        else:
            self._t = t
        self._wall0 = time.perf_counter() - t / self.speed if self.speed > 0 else time.perf_counter()

    def now(self) -> float:
        return self.steps * self.step if self.step else self._t

    def sleep(self, dt: float) -> None:
        if self.step:
            n = round(dt / self.step)
            if dt > 0 and n == 0:
                n = 1
            self.steps += max(0, n)
        else:
            self._t += max(0.0, dt)
        if self.speed > 0:  # pacing only: what the app sees is the recorded time either way
            lag = self._wall0 + self.now() / self.speed - time.perf_counter()
            if lag > 0:
                time.sleep(lag)
