"""Temporal filtering of a pose on SE(3), with gating and an explicit lost state.

Why not a Kalman filter over Euler angles (as in 2017): Euler angles wrap and
become singular, and averaging them averages nothing meaningful. Here the
rotation is blended along the geodesic (R <- R exp(a log(R^T R_meas))) and the
translation linearly, with gains from time constants on the backend's clock.
A measurement too far from the filtered pose is rejected (the hand pulling
the estimate away is the usual cause); too many rejections or misses in a row,
or too long without a fused measurement, drop the track: ``Track.LOST``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from romeo_sdk.geometry import rotation_angle, so3_exp, so3_log
from romeo_sdk.perception.estimate import Track


@dataclass
class SE3FilterConfig:
    tau_position: float = 0.06  # s; time constant of the translation blend
    tau_rotation: float = 0.06  # s
    min_gain: float = 0.4  # gain when frames share a stamp (dt = 0) or come faster than tau
    gate_position: float = 0.04  # m; a measurement further than this from the filter is rejected
    gate_rotation: float = math.radians(25)
    lost_after_frames: int = 6  # consecutive frames without a fused measurement
    lost_after_s: float = 0.75  # backend seconds without a fused measurement
    lost_after_occluded_s: float = 5.0  # ... when something in front of the handle explains it


class SE3Filter:
    def __init__(self, config: SE3FilterConfig | None = None) -> None:
        self.config = config or SE3FilterConfig()
        self.reset()

    def reset(self) -> None:
        self.T: np.ndarray | None = None
        self.last_stamp: float | None = None
        self.misses = 0

    @property
    def active(self) -> bool:
        return self.T is not None

    def _gain(self, tau: float, dt: float) -> float:
        g = 1.0 - math.exp(-max(dt, 0.0) / tau) if tau > 0 else 1.0
        return max(self.config.min_gain, g)

    def gate(self, T_meas: np.ndarray) -> tuple[bool, float, float]:
        """Whether a measurement is consistent with the filter: (ok, metres, radians)."""
        if self.T is None:
            return True, 0.0, 0.0
        dp = float(np.linalg.norm(T_meas[:3, 3] - self.T[:3, 3]))
        dr = rotation_angle(self.T[:3, :3], T_meas[:3, :3])
        c = self.config
        return dp <= c.gate_position and dr <= c.gate_rotation, dp, dr

    def update(self, T_meas: np.ndarray, stamp: float, weight: float = 1.0) -> Track:
        """Fuse a measurement that passed :meth:`gate` (or start a track); ``weight`` in (0, 1]
        scales the gains down for a measurement known to be weak (a half-hidden lever)."""
        if self.T is None:
            self.T = T_meas.copy()
            self.last_stamp, self.misses = stamp, 0
            return Track.NEW
        dt = stamp - (self.last_stamp if self.last_stamp is not None else stamp)
        gp = weight * self._gain(self.config.tau_position, dt)
        gr = weight * self._gain(self.config.tau_rotation, dt)
        T = self.T.copy()
        T[:3, 3] += gp * (T_meas[:3, 3] - T[:3, 3])
        R = T[:3, :3]
        R = R @ so3_exp(gr * so3_log(R.T @ T_meas[:3, :3]))
        u, _, vt = np.linalg.svd(R)  # keep it a rotation despite rounding
        T[:3, :3] = u @ vt
        self.T = T
        self.last_stamp, self.misses = stamp, 0
        return Track.TRACKING

    def miss(self, stamp: float, occluded: bool = False) -> Track:
        """No usable measurement this frame: coast, or drop the track.

        ``occluded`` excuses the miss (a hand in front of the handle, as when
        grasping it): only the longer ``lost_after_occluded_s`` applies.
        """
        if self.T is None:
            return Track.LOST
        c = self.config
        since = stamp - self.last_stamp if self.last_stamp is not None else 0.0
        if occluded:
            lost = since > c.lost_after_occluded_s
        else:
            self.misses += 1
            lost = self.misses >= c.lost_after_frames or since > c.lost_after_s
        if lost:
            self.reset()
            return Track.LOST
        return Track.COASTING
