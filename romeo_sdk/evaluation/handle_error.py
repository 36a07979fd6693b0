"""How far a handle estimate is from the simulator's truth (evaluation and tests only)."""

from __future__ import annotations

import math

import numpy as np

from romeo_sdk.geometry import rotation_angle
from romeo_sdk.perception.estimate import HandleEstimate


def ground_truth_error(est: HandleEstimate, T_camera_handle_true: np.ndarray) -> dict[str, float]:
    """Errors of an estimate against a true handle frame (evaluation only)."""
    T = est.T_camera_handle
    return {
        "position_mm": 1000 * float(np.linalg.norm(T[:3, 3] - T_camera_handle_true[:3, 3])),
        "axis_deg": math.degrees(math.acos(np.clip(T[:3, 0] @ T_camera_handle_true[:3, 0], -1, 1))),
        "normal_deg": math.degrees(math.acos(np.clip(T[:3, 2] @ T_camera_handle_true[:3, 2], -1, 1))),
        "rotation_deg": math.degrees(rotation_angle(T[:3, :3], T_camera_handle_true[:3, :3])),
    }
