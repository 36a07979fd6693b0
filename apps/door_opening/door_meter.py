"""How far the door has swung, from the depth camera alone.

The panel between the handle and the hinge stays in view while the hand pulls.
Its points, seen from above in the closed door's frame (u along the door
toward the hinge, h out of the door toward the robot), lie on the line
``h = (R - u) tan(phi)``: one 2D line fit gives the opening angle ``phi`` and,
once the door has moved, the hinge distance ``R`` too. A line RANSAC (seeded,
so runs repeat) keeps the hand and forearm, which stand in front of the
panel, out of the fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from romeo_sdk.interfaces.camera import RGBDFrame
from romeo_sdk.perception.plane import sample_points

from .geometry import DoorGeometry


@dataclass(frozen=True)
class DoorReading:
    ok: bool
    angle: float = 0.0  # rad, positive = open
    hinge_radius: float | None = None  # m, handle axis to hinge, when the swing makes it observable
    inliers: int = 0
    reason: str = ""


@dataclass
class DoorMeterConfig:
    u_range: tuple[float, float] = (0.04, 0.40)  # m from the handle axis toward the hinge
    height_range: tuple[float, float] = (-0.35, 0.25)  # m about the handle axis (the arm hangs below)
    h_range: tuple[float, float] = (-0.03, 0.40)
    threshold: float = 0.008  # m, inlier distance to the line
    iterations: int = 120
    min_inliers: int = 60
    min_radius_angle: float = 0.06  # rad; below, the hinge distance is not observable
    # the lines a panel can make: a door swings from shut (a little past, within the frame's play)
    # to a right angle, about a hinge this far (m) from the handle axis
    angle_range: tuple[float, float] = (-0.1, 1.6)
    radius_range: tuple[float, float] = (0.3, 1.6)
    expect_window: float = 0.12  # rad about an expected angle searched first (see ``read``)
    expect_min_share: float = 0.5  # a line there must hold this share of the best line's inliers
    seed: int = 0


class DoorAngleMeter:
    def __init__(self, door: DoorGeometry, config: DoorMeterConfig | None = None) -> None:
        self.door = door
        self.config = config or DoorMeterConfig()

    def read(self, frame: RGBDFrame, expect: float | None = None) -> DoorReading:
        """The panel's angle in ``frame``; ``expect`` (rad): what another sensor says it is.

        With ``expect`` (the rigidly held hand's turn about the hinge), the
        panel's line is also looked for within ``expect_window`` of it, and
        preferred if it holds ``expect_min_share`` of the best line's points:
        the arm in front of the panel can line up with more points than the
        panel shows. A few stray points
        near the hint do not outweigh a panel seen elsewhere, so a hand that
        slipped on the grip cannot make the meter agree with it.
        """
        c, d = self.config, self.door
        k = frame.intrinsics
        stride = max(1, k.width // 160)
        pts = sample_points(np.asarray(frame.depth), k, stride)
        if len(pts) < c.min_inliers:
            return DoorReading(False, reason="too few valid depth pixels")
        T = np.asarray(frame.T_base_camera, float)
        P = pts @ T[:3, :3].T + T[:3, 3] - d.axis_point
        u = P @ d.toward_hinge
        h = P @ d.normal
        z = P @ d.up
        sel = ((u > c.u_range[0]) & (u < c.u_range[1]) & (z > c.height_range[0]) & (z < c.height_range[1])
               & (h > c.h_range[0]) & (h < c.h_range[1]))
        u, h = u[sel], h[sel]
        if len(u) < c.min_inliers:
            return DoorReading(False, reason=f"only {len(u)} depth points on the panel beside the handle")
        best, best_n = self._ransac(u, h, None)
        if expect is not None:
            near, near_n = self._ransac(u, h, expect)
            if near is not None and near_n >= max(c.min_inliers, c.expect_min_share * best_n):
                best, best_n = near, near_n
        if best is None or best_n < c.min_inliers:
            return DoorReading(False, inliers=best_n, reason="no straight panel beside the handle")
        a, b = best
        inl = np.abs(h - (a + b * u)) / math.sqrt(1 + b * b) < c.threshold
        b, a = np.polyfit(u[inl], h[inl], 1)
        if not self._plausible(a, b):
            return DoorReading(False, inliers=int(inl.sum()), reason="the panel's line fit no door swing")
        angle = math.atan(-b)
        radius = a / math.tan(angle) if angle > c.min_radius_angle else None
        return DoorReading(True, angle, radius, int(inl.sum()))

    def _plausible(self, a: float, b: float) -> bool:
        """Whether the line ``h = a + b u`` is one a swinging panel can make.

        The arm reaching to the handle makes lines too, and where it hides most
        of the panel one can hold more points than the panel does, and read a
        door opened toward the robot as one swung away from it.
        """
        c = self.config
        angle = math.atan(-b)
        if not c.angle_range[0] <= angle <= c.angle_range[1]:
            return False
        return angle <= c.min_radius_angle or c.radius_range[0] <= a / math.tan(angle) <= c.radius_range[1]

    def _ransac(self, u: np.ndarray, h: np.ndarray, expect: float | None) -> tuple[tuple[float, float] | None, int]:
        c = self.config
        rng = np.random.default_rng(c.seed)
        best, best_n = None, 0
        for _ in range(c.iterations):
            i, j = rng.integers(0, len(u), 2)
            du, dh = u[j] - u[i], h[j] - h[i]
            if abs(du) < 0.05:
                continue
            b = dh / du
            a = h[i] - b * u[i]
            if not self._plausible(a, b):
                continue
            if expect is not None and abs(math.atan(-b) - expect) > c.expect_window:
                continue
            res = np.abs(h - (a + b * u)) / math.sqrt(1 + b * b)
            n = int((res < c.threshold).sum())
            if n > best_n:
                best, best_n = (a, b), n
        return best, best_n
