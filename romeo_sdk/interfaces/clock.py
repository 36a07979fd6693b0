"""The backend's clock: the only source of time for control logic."""

from __future__ import annotations

from abc import ABC, abstractmethod


class Clock(ABC):
    """Time as the backend sees it.

    In simulation ``sleep`` advances the physics (lock-step), so a run is
    deterministic and faster than real time; on a robot it is wall time; on a
    replay it is the recording's time. Logic must never call ``time.time()``.
    """

    @abstractmethod
    def now(self) -> float:
        """Seconds since the backend connected."""

    @abstractmethod
    def sleep(self, dt: float) -> None:
        """Let ``dt`` seconds of backend time pass."""
