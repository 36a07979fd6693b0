"""The door as the app understands it: the perceived handle, its grasp and the hinge arc.

Every move of the app is a pose in this geometry (handle frame, door arc), so
a longer lever, a handle further off the door or a hinge on the other side
changes the motion without a single fixed wrist-frame delta.

Frames: ``T_base_handle`` is the localizer's handle frame in the robot base
(origin on the rotation axis at the door face, x along the lever toward its
free end, which points at the hinge, z the door normal toward the robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from romeo_sdk.geometry import make_T, rot_y, rot_z, so3_exp, so3_log


def rotation_about_line(axis: np.ndarray, point: np.ndarray, angle: float) -> np.ndarray:
    """The rigid motion turning space by ``angle`` about the line through ``point`` along ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    R = so3_exp(a * angle)
    return make_T(R, point - R @ point)


@dataclass
class DoorGeometry:
    T_base_handle: np.ndarray  # perceived, door closed
    length: float  # m, axis to the lever's free end
    standoff: float  # m, door face to the grip axis
    up: np.ndarray  # base-frame up (the robot stands upright)

    @property
    def normal(self) -> np.ndarray:
        return self.T_base_handle[:3, 2]

    @property
    def axis_point(self) -> np.ndarray:
        return self.T_base_handle[:3, 3]

    @property
    def lever_dir(self) -> np.ndarray:
        return self.T_base_handle[:3, 0]

    @property
    def toward_hinge(self) -> np.ndarray:
        """Horizontal direction in the door plane from the handle toward the hinge."""
        d = self.lever_dir - self.up * (self.lever_dir @ self.up)
        return d / np.linalg.norm(d)

    def door_up(self) -> np.ndarray:
        u = self.up - self.normal * (self.normal @ self.up)
        return u / np.linalg.norm(u)

    def grip_point(self, fraction: float) -> np.ndarray:
        T = self.T_base_handle
        return T[:3, 3] + T[:3, 0] * fraction * self.length + T[:3, 2] * self.standoff

    # ------------------------------------------------------------- the grasp
    def grasp_pose(self, fraction: float, tilt: float, region_center: np.ndarray, yaw: float = 0.0
                   ) -> np.ndarray:
        """Tip pose that puts the grip at the hand's grasp region, across the fingers.

        Palm over the grip, fingers into the door, tilted down by ``tilt`` about
        the grip: the hand closes around a horizontal lever from above (the
        tip frame: x along the fingers, y out of the palm, z across them).
        ``yaw`` turns the hand about the palm normal, which the grip tolerates
        within the gripper's grasp angle and which spares the wrist its limits.
        """
        n, up = self.normal, self.door_up()
        x_t, y_t = -n, -up
        R = np.column_stack([x_t, y_t, np.cross(x_t, y_t)]) @ rot_z(tilt) @ rot_y(yaw)
        g = self.grip_point(fraction)
        return make_T(R, g - R @ np.asarray(region_center, float))

    @staticmethod
    def offset_pose(T_tip: np.ndarray, palm_out: float = 0.0, toward: np.ndarray | None = None,
                    distance: float = 0.0) -> np.ndarray:
        """``T_tip`` moved ``palm_out`` m away from what the palm faces, then ``distance`` along ``toward``."""
        T = T_tip.copy()
        T[:3, 3] -= T[:3, 1] * palm_out
        if toward is not None:
            T[:3, 3] += np.asarray(toward, float) * distance
        return T

    # ------------------------------------------------------------- handle turn
    def turn_sign(self) -> float:
        """Sign of a rotation about the door normal that moves the lever's free end down."""
        y_h = np.cross(self.normal, self.lever_dir)
        return 1.0 if y_h @ self.up < 0 else -1.0

    def turn(self, angle: float) -> np.ndarray:
        """Motion of the handle turned down by ``angle`` about its axis."""
        return rotation_about_line(self.normal, self.axis_point, self.turn_sign() * angle)

    # ------------------------------------------------------------- the door arc
    def hinge_point(self, radius: float) -> np.ndarray:
        return self.axis_point + self.toward_hinge * radius

    def open_axis(self) -> np.ndarray:
        """Hinge axis direction whose positive rotation swings the handle toward the robot."""
        a = self.up
        v = np.cross(a, self.axis_point - self.hinge_point(1.0))
        return a if v @ self.normal > 0 else -a

    def swing(self, angle: float, radius: float) -> np.ndarray:
        """Motion of the door opened by ``angle`` (rad) about a hinge ``radius`` m from the handle axis."""
        return rotation_about_line(self.open_axis(), self.hinge_point(radius), angle)

    def opening_angle(self, R_start: np.ndarray, R_now: np.ndarray) -> float:
        """Door rotation implied by a rigidly held hand turning from ``R_start`` to ``R_now``."""
        w = so3_log(R_now @ R_start.T)
        return float(w @ self.open_axis())


def angle_between(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> float:
    """Signed angle from ``a`` to ``b`` about ``axis`` (vectors projected onto its normal plane)."""
    axis = axis / np.linalg.norm(axis)
    a = a - axis * (a @ axis)
    b = b - axis * (b @ axis)
    return math.atan2(float(np.cross(a, b) @ axis), float(a @ b))
