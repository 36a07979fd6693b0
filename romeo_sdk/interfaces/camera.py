"""RGB-D sensor interface and its data types."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels, for the image as delivered.

    Pixel (u, v) = (column, row) has its centre at integer coordinates, so for a
    centred optical axis ``cx = (width - 1) / 2``. The optical frame is x right,
    y down, z forward (the scene), right-handed.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    min_range: float  # metres; closer returns are invalid (NaN)
    max_range: float  # metres; further returns are invalid (NaN)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def fov_deg(self) -> tuple[float, float]:
        """Horizontal and vertical field of view."""
        return (
            float(np.degrees(2 * np.arctan(self.width / (2 * self.fx)))),
            float(np.degrees(2 * np.arctan(self.height / (2 * self.fy)))),
        )

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same optics sampled at another resolution (e.g. VGA -> QVGA)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width, height, self.fx * sx, self.fy * sy,
            (width - 1) / 2 + (self.cx - (self.width - 1) / 2) * sx,
            (height - 1) / 2 + (self.cy - (self.height - 1) / 2) * sy,
            self.min_range, self.max_range,
        )


@dataclass(frozen=True)
class RGBDFrame:
    """One registered RGB-D capture.

    ``rgb`` is uint8 HxWx3; ``depth`` is float32 HxW in metres along the optical
    axis, NaN where invalid (out of range, dropout, nothing hit).
    ``T_base_camera`` is the optical frame in the robot base frame at capture time.
    """

    rgb: np.ndarray
    depth: np.ndarray
    stamp: float  # backend clock, seconds
    frame_id: int  # increases by one per delivered frame
    intrinsics: CameraIntrinsics
    T_base_camera: np.ndarray

    def __post_init__(self) -> None:
        h, w = self.intrinsics.height, self.intrinsics.width
        if self.rgb.shape != (h, w, 3) or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be uint8 {h}x{w}x3, got {self.rgb.dtype} {self.rgb.shape}")
        if self.depth.shape != (h, w) or self.depth.dtype != np.float32:
            raise ValueError(f"depth must be float32 {h}x{w}, got {self.depth.dtype} {self.depth.shape}")


class RGBDSensor(ABC):
    """A depth camera with registered colour."""

    name: str

    @property
    @abstractmethod
    def intrinsics(self) -> CameraIntrinsics:
        """Intrinsics at the current resolution."""

    @abstractmethod
    def T_base_camera(self) -> np.ndarray:
        """Current optical-frame pose in the robot base frame (moves with the head)."""

    @abstractmethod
    def read(self) -> RGBDFrame:
        """The latest frame at the backend's current time."""

    @abstractmethod
    def set_resolution(self, name: str) -> None:
        """Select a resolution the profile offers, e.g. ``"vga"`` or ``"qvga"``."""
