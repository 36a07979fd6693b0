"""The clock apps see: the backend's, with the safety layer ticking inside ``sleep``."""

from __future__ import annotations

from collections.abc import Callable

from romeo_sdk.control.safety import real_number
from romeo_sdk.errors import CommandError
from romeo_sdk.interfaces.clock import Clock


class SupervisedClock(Clock):
    """Splits every sleep into control ticks and runs the safety checks between them.

    So the watchdog fires 100 ms after the last command even inside one long
    ``sleep`` (in simulation, time only passes inside sleeps).
    """

    def __init__(self, inner: Clock, tick: float) -> None:
        self.inner = inner
        self.tick = tick
        self.on_tick: list[Callable[[float], None]] = []
        self._last_end: float | None = None

    def now(self) -> float:
        return self.inner.now()

    def sleep(self, dt: float) -> None:
        """Sleep ``dt`` s of backend time, in control ticks.

        ``dt`` must be a finite number >= 0: a NaN would never compare as
        done and an infinity never ends, and either would leave the safety
        checks to run forever in place of the app.
        """
        dt = real_number(dt, "clock.sleep: dt (s)")
        if dt < 0:
            raise CommandError(f"clock.sleep: dt must be >= 0 s, got {dt}")
        start = self.inner.now()
        # a control loop's sleep counts from the end of its last one when the app computed for less
        # than a tick in between: on a wall-clock robot the loop then keeps its period instead of
        # running at period plus compute time. In lock-step simulation no time passes between two
        # sleeps, so this changes nothing there.
        if self._last_end is not None and 0.0 < start - self._last_end < self.tick:
            start = self._last_end
        end = start + dt
        while True:
            remaining = end - self.inner.now()
            if remaining <= 1e-9:
                break
            self.inner.sleep(min(self.tick, remaining))
            now = self.inner.now()
            for check in self.on_tick:
                check(now)
        self._last_end = max(end, self.inner.now()) if dt > 0 else self._last_end
