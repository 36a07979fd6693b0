"""Rigid transforms as 4x4 numpy arrays; the SO(3) maths is pinocchio's.

Naming: ``T_a_b`` is frame b expressed in frame a, so ``p_a = T_a_b @ p_b`` and
``T_a_c = T_a_b @ T_b_c``. Quaternions follow PyBullet's (x, y, z, w) order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin


def make_T(R: np.ndarray | None = None, p: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
    """Homogeneous transform from a rotation matrix and a translation."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = np.asarray(p, dtype=float)
    return T


def inv_T(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, without a general matrix inverse."""
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_R(rpy: Sequence[float]) -> np.ndarray:
    """URDF convention: fixed-axis roll, pitch, yaw, i.e. R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    return pin.rpy.rpyToMatrix(r, p, y)


def quat_to_R(q_xyzw: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w), normalised first (PyBullet's are, to float precision)."""
    x, y, z, w = (float(v) for v in q_xyzw)
    q = pin.Quaternion(w, x, y, z)
    if q.norm() == 0:
        raise ValueError("the zero quaternion is no rotation")
    return q.normalized().toRotationMatrix()


def R_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix to a unit quaternion (x, y, z, w)."""
    q = pin.Quaternion(np.asarray(R, dtype=float))
    q.normalize()
    xyzw = np.array(q.coeffs())
    return -xyzw if xyzw[3] < 0 else xyzw  # one of the two: w >= 0


def pose_to_T(pos: Sequence[float], quat_xyzw: Sequence[float]) -> np.ndarray:
    return make_T(quat_to_R(quat_xyzw), pos)


def T_to_pose(T: np.ndarray) -> tuple[list[float], list[float]]:
    return T[:3, 3].tolist(), R_to_quat(T[:3, :3]).tolist()


def so3_exp(w: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rotation matrix of an axis-angle vector (pinocchio's ``exp3``)."""
    return pin.exp3(np.asarray(w, dtype=float).reshape(3))


def so3_log(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix (pinocchio's ``log3``, stable near 0 and near pi).

    The control loop calls this thousands of times an episode: pinocchio's is
    about ten times faster than numpy's scalar maths. A NaN in stays a NaN out,
    never a made-up rotation.
    """
    R = np.asarray(R, dtype=float)
    if not np.isfinite(R[0, 0] + R[1, 1] + R[2, 2]):
        return np.full(3, np.nan)
    return pin.log3(R)


def motion_axis(T_a_0: np.ndarray, T_a_1: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The line about which a body moved from ``T_a_0`` to ``T_a_1`` (both in frame a) turned.

    Returns the angle (rad), the unit direction and the axis point nearest a's
    origin, from the twist of ``T_a_1 T_a_0^-1`` (pinocchio's ``log6``): the
    point is ``w x v / |w|^2``. A motion with no turn has no axis: (0, 0, 0).
    """
    R = T_a_1[:3, :3] @ T_a_0[:3, :3].T
    twist = pin.log6(pin.SE3(R, T_a_1[:3, 3] - R @ T_a_0[:3, 3]))
    w, v = np.array(twist.angular), np.array(twist.linear)
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return 0.0, np.zeros(3), np.zeros(3)
    return th, w / th, np.cross(w, v) / (th * th)


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic distance (rad) between two rotations."""
    return float(np.linalg.norm(so3_log(R_a.T @ R_b)))


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """Distance (m) and rotation angle (rad) between two poses."""
    d = T_b[:3, 3] - T_a[:3, 3]
    return math.sqrt(float(d @ d)), rotation_angle(T_a[:3, :3], T_b[:3, :3])
