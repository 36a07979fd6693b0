"""What a handle localizer reports: the door plane and the handle's 6D frame, with a status."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

import numpy as np


class Status(StrEnum):
    OK = "ok"
    NO_DOOR = "no_door"  # no vertical plane with enough support in view
    NO_HANDLE = "no_handle"  # a door, but nothing handle-shaped in front of it
    AMBIGUOUS = "ambiguous"  # several handle-shaped candidates: never a silent guess


class Track(StrEnum):
    """Where the temporal filter stands."""

    NEW = "new"  # first measurement of a track (no prior)
    TRACKING = "tracking"  # measurement agreed with the prior and was fused
    COASTING = "coasting"  # no usable measurement this frame; the prior is reported
    LOST = "lost"  # too long without a measurement: the prior was dropped


@dataclass(frozen=True)
class DoorPlane:
    """The plane n.p + d = 0 in the camera frame, n a unit normal pointing toward the camera
    (so ``height(p) = n.p + d`` is positive in front of the door)."""

    normal: np.ndarray
    d: float
    inliers: int
    rms: float  # m, residual of the inliers

    def height(self, points: np.ndarray) -> np.ndarray:
        return points @ self.normal + self.d

    def project(self, points: np.ndarray) -> np.ndarray:
        """Feet of the points on the plane."""
        return points - np.outer(self.height(points), self.normal)


@dataclass(frozen=True)
class HandleEstimate:
    """One localizer answer for one frame.

    ``T_camera_handle``: origin on the handle's rotation axis at the door face,
    x along the lever toward its free end, z the door normal toward the camera.
    ``hinge_side`` is where the hinge is, as the camera sees it: the lever of a
    door handle points from its axis toward the hinge.
    """

    status: Status
    stamp: float
    frame_id: int
    elapsed_s: float
    T_camera_handle: np.ndarray | None = None
    door_plane: DoorPlane | None = None
    length: float | None = None  # m, rotation axis to the lever's free end
    standoff: float | None = None  # m, door face to the grip's axis
    grip_radius: float | None = None  # m
    hinge_side: Literal["left", "right"] | None = None
    confidence: float = 0.0
    track: Track = Track.NEW
    candidates: int = 0  # handle-shaped clusters seen this frame
    reason: str = ""  # why the status is not ok, or what was assumed
    roi: tuple[int, int, int, int] | None = None  # (u0, v0, u1, v1) searched, pixels
    grip_pixels: np.ndarray | None = field(default=None, repr=False)  # (M, 2) u, v of the grip points

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def summary(self, timing: bool = True) -> str:
        """One line for people; ``timing=False`` leaves out the wall-clock cost, which no re-run repeats."""
        if not self.ok or self.T_camera_handle is None:
            return f"{self.status.value}: {self.reason}"
        p = self.T_camera_handle[:3, 3]
        return (f"ok ({self.track.value}) axis at [{p[0]:+.3f} {p[1]:+.3f} {p[2]:+.3f}] m, "
                f"lever {100 * (self.length or 0):.1f} cm, stand-off {100 * (self.standoff or 0):.1f} cm, "
                f"hinge {self.hinge_side}, confidence {self.confidence:.2f}"
                + (f", {1000 * self.elapsed_s:.1f} ms" if timing else ""))
