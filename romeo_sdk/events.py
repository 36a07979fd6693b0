"""Where an app's own story goes: phase events, estimated transforms and its configuration.

An app reports to ``robot.events`` and never asks what listens. Recording a
run makes the recorder the sink (the events land in the MCAP file beside what
the robot saw); a replay makes the comparison with the recording the sink (the
re-run's events are held to the recorded ones); otherwise nothing listens.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np


class EventSink(ABC):
    @abstractmethod
    def log_event(self, text: str, stamp: float, level: str = "INFO", name: str = "romeo") -> None:
        """A line of the app's story at ``stamp`` (backend time), e.g. a phase that started or failed."""

    @abstractmethod
    def log_transform(self, parent: str, child: str, T: np.ndarray, stamp: float) -> None:
        """``T_parent_child`` as the app estimated it (a handle, a door plane)."""

    @abstractmethod
    def log_handle_marker(self, T_base_handle: np.ndarray, length: float, stamp: float) -> None:
        """A handle estimate drawn for people (a scene marker), beside its transform."""

    @abstractmethod
    def add_metadata(self, name: str, data: dict[str, Any]) -> None:
        """What it takes to re-run the app (its name and configuration), once per run."""


class NullEventSink(EventSink):
    """Nothing listens: every report is dropped."""

    def log_event(self, text: str, stamp: float, level: str = "INFO", name: str = "romeo") -> None:
        return None

    def log_transform(self, parent: str, child: str, T: np.ndarray, stamp: float) -> None:
        return None

    def log_handle_marker(self, T_base_handle: np.ndarray, length: float, stamp: float) -> None:
        return None

    def add_metadata(self, name: str, data: dict[str, Any]) -> None:
        return None
