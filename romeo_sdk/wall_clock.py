"""The clock of a real robot (or of anything reached over a network): wall time since connect.

The one place outside benchmarks where the SDK reads the system clock: logic
still asks the backend's clock, which on a robot is this.
"""

from __future__ import annotations

import math
import time

from romeo_sdk.errors import CommandError
from romeo_sdk.interfaces.clock import Clock


def checked_duration(dt: object) -> float:
    """``dt`` as seconds to sleep, or a ``CommandError``: a NaN would never end, a negative never begin."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt < 0:
        raise CommandError(f"sleep takes a finite number of seconds >= 0, got {dt!r}")
    return float(dt)


class WallClock(Clock):
    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def restart(self) -> None:
        """Time 0 is now (a backend calls this when it connects)."""
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0

    def sleep(self, dt: float) -> None:
        time.sleep(checked_duration(dt))
