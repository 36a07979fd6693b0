"""Perception: door-handle localization from the robot's own RGB-D camera.

    from romeo_sdk.perception import HandleLocalizer
    loc = HandleLocalizer()
    frame = robot.camera.read()
    est = loc.localize(frame)
    if est.ok:
        T_base_handle = frame.T_base_camera @ est.T_camera_handle
"""

from __future__ import annotations

from romeo_sdk.errors import RomeoError
from romeo_sdk.perception.estimate import DoorPlane, HandleEstimate, Status, Track
from romeo_sdk.perception.localizer import HandleLocalizer, LocalizerConfig
from romeo_sdk.perception.seed2017 import SeedConfig, SeedLocalizer

METHODS = ("ours", "seed")


def make_localizer(method: str = "ours", **options) -> HandleLocalizer | SeedLocalizer:
    """``ours`` (HandleLocalizer) or ``seed`` (the 2017 pipeline, as the baseline)."""
    if method == "ours":
        return HandleLocalizer(LocalizerConfig(**options))
    if method == "seed":
        return SeedLocalizer(SeedConfig(**options))
    raise RomeoError(f"unknown perception method '{method}'; choose one of {', '.join(METHODS)}")


__all__ = ["METHODS", "DoorPlane", "HandleEstimate", "HandleLocalizer", "LocalizerConfig", "SeedConfig",
           "SeedLocalizer", "Status", "Track", "make_localizer"]
