"""The door-opening app: ROMEO finds a door handle, opens the door, and can close it again.

It depends only on ``romeo_sdk`` interfaces, so the same code runs on every
backend (simulation, replay, NAOqi).
"""

from .app import CLOSE_PHASES, OPEN_PHASES, DoorOpeningApp
from .config import DoorAppConfig
from .episode import EpisodeResult, PhaseError, PhaseRecord

__all__ = ["CLOSE_PHASES", "OPEN_PHASES", "DoorAppConfig", "DoorOpeningApp", "EpisodeResult", "PhaseError",
           "PhaseRecord"]
