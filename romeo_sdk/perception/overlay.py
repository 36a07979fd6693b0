"""Drawing a handle estimate over the camera image, for people to check it at a glance."""

from __future__ import annotations

import numpy as np

from romeo_sdk.interfaces.camera import CameraIntrinsics


def draw_estimate(rgb: np.ndarray, k: CameraIntrinsics, T_est: np.ndarray | None,
                  T_true: np.ndarray | None = None, length: float = 0.1) -> np.ndarray:
    """The estimated handle frame (x red, y green, z blue; a ring on the axis) over the RGB,
    and the true axis point as a white cross when it is known (simulation)."""
    import cv2

    img = np.ascontiguousarray(rgb.copy())

    def uv(T, p):
        q = T[:3, :3] @ p + T[:3, 3]
        return (round(float(k.fx * q[0] / q[2] + k.cx)), round(float(k.fy * q[1] / q[2] + k.cy)))

    if T_true is not None:
        o = uv(T_true, np.zeros(3))
        cv2.drawMarker(img, o, (255, 255, 255), cv2.MARKER_CROSS, 14, 2)
    if T_est is not None:
        o = uv(T_est, np.zeros(3))
        for axis, col in ((0, (230, 40, 40)), (1, (40, 200, 40)), (2, (40, 90, 255))):
            e = np.zeros(3)
            e[axis] = length if axis == 0 else length / 2
            cv2.line(img, o, uv(T_est, e), col, 2, cv2.LINE_AA)
        cv2.circle(img, o, 6, (255, 220, 0), 2, cv2.LINE_AA)
    return img
