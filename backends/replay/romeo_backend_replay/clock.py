"""The replay clock: the recording's time, advanced by the app's own sleeps."""

from __future__ import annotations

import math
import time

from romeo_sdk.errors import CommandError
from romeo_sdk.interfaces.clock import Clock
from romeo_sdk.recording.recorder import RecordingError


class ReplayClock(Clock):
    """Lands on the recorded instants.

    A recording from a lock-step simulator keeps its clock step: time is then an
    integer count of steps times that step, computed as the simulator computed
    it, so every instant the app asks about is the float it was when recorded.
    Otherwise time is the sum of the sleeps. ``speed`` > 0 paces the replay at
    that many times real time (0 runs as fast as the app computes).

    A step that does not move time forward (0, negative, NaN, infinite) is
    refused: every sleep would leave the clock where it was, and an app waiting
    for time to pass would wait at full CPU for good.
    """

    def __init__(self, step: float | None, speed: float = 0.0) -> None:
        if step is not None and not (math.isfinite(step) and step > 0):
            raise RecordingError(f"the replay clock's step must be a positive number of seconds, not {step!r}: "
                                 "with it time would never advance (the recording's clock_step is damaged; "
                                 "record the run again)")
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
        """Time moves on by ``dt`` (not at all for 0 or less, as a deadline already past asks)."""
        if not math.isfinite(dt):
            raise CommandError(f"sleep takes a finite number of seconds, not {dt}: a NaN or infinite wait "
                               "comes from a computation that went wrong")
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
