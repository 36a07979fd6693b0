"""A hand that opens and closes to a fraction."""

from __future__ import annotations

from abc import ABC, abstractmethod


class Gripper(ABC):
    """Aperture is a fraction: 0 = closed, 1 = open (NAOqi's convention for RHand)."""

    name: str

    @abstractmethod
    def set_aperture(self, fraction: float, speed: float = 1.0) -> None:
        """Move towards ``fraction`` at ``speed`` (fraction of full travel per second)."""

    def open(self) -> None:
        self.set_aperture(1.0)

    def close(self) -> None:
        self.set_aperture(0.0)

    @abstractmethod
    def aperture(self) -> float:
        """Measured aperture fraction. It stalls above the target when something is in the hand."""

    @abstractmethod
    def target(self) -> float:
        """Last commanded aperture fraction."""

    @abstractmethod
    def is_holding(self) -> bool:
        """True only while the closed hand actually holds an object."""
