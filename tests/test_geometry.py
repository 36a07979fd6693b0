"""romeo_sdk.geometry: transforms and the SO(3)/SE(3) maths it takes from pinocchio."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from romeo_sdk.geometry import (
    R_to_quat,
    inv_T,
    make_T,
    motion_axis,
    pose_error,
    quat_to_R,
    rot_x,
    rot_y,
    rot_z,
    rotation_angle,
    rpy_to_R,
    so3_exp,
    so3_log,
)

angle = st.floats(-math.pi, math.pi, allow_nan=False)
vec = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-3 else np.array([0.0, 0.0, 1.0])


@given(vec, st.floats(0.0, math.pi - 1e-3))
def test_log_undoes_exp_below_pi(axis, th):
    w = _unit(axis) * th
    R = so3_exp(w)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(so3_log(R), w, atol=1e-9)


def test_exp_is_rodrigues_about_each_axis():
    for a in (0.3, -2.0, math.pi):
        assert np.allclose(so3_exp([a, 0, 0]), rot_x(a)) and np.allclose(so3_exp([0, a, 0]), rot_y(a))
        assert np.allclose(so3_exp([0, 0, a]), rot_z(a))


def test_log_near_pi_keeps_the_axis():
    k = _unit([1.0, -2.0, 0.5])
    R = so3_exp(k * (math.pi - 1e-9))
    w = so3_log(R)
    assert np.linalg.norm(w) == pytest.approx(math.pi, abs=1e-6)
    assert abs(abs(_unit(w) @ k) - 1.0) < 1e-6


def test_nan_in_is_nan_out():
    R = np.eye(3)
    R[1, 1] = np.nan
    assert np.all(np.isnan(so3_log(R)))


@given(vec, angle)
def test_quaternions_round_trip_with_w_non_negative(axis, th):
    R = so3_exp(_unit(axis) * th)
    q = R_to_quat(R)
    assert q[3] >= 0 and np.linalg.norm(q) == pytest.approx(1.0)
    assert np.allclose(quat_to_R(q), R, atol=1e-12)
    assert np.allclose(quat_to_R(-q), R, atol=1e-12)  # the other sign is the same rotation


def test_quaternion_order_is_x_y_z_w():
    s = math.sin(0.25)
    assert np.allclose(quat_to_R([0.0, 0.0, s, math.cos(0.25)]), rot_z(0.5))
    with pytest.raises(ValueError, match="zero quaternion"):
        quat_to_R([0, 0, 0, 0])


def test_rpy_is_urdf_fixed_axis():
    assert np.allclose(rpy_to_R([0.1, -0.4, 2.0]), rot_z(2.0) @ rot_y(-0.4) @ rot_x(0.1))


@given(vec, angle, vec)
def test_motion_axis_is_the_line_turned_about(axis, th, point):
    n, c = _unit(axis), np.asarray(point, float)
    R = so3_exp(n * th)
    T_turn = make_T(R, c - R @ c)  # about the line through c along n
    T0 = make_T(rot_x(0.3) @ rot_y(-0.2), [0.4, -0.1, 0.9])
    got_th, got_n, got_c = motion_axis(T0, T_turn @ T0)
    if abs(th) < 1e-3:
        return
    assert got_th == pytest.approx(abs(th), abs=1e-9)
    assert abs(got_n @ n) == pytest.approx(1.0, abs=1e-9)
    off = got_c - c  # on the line: the offset runs along it; and nearest the origin
    assert np.linalg.norm(off - (off @ n) * n) < 1e-7
    assert abs(got_c @ got_n) < 1e-7


def test_pose_error_and_inverse():
    T = make_T(rot_z(0.4) @ rot_x(-1.0), [0.3, 0.2, -0.1])
    assert np.allclose(inv_T(T) @ T, np.eye(4))
    U = make_T(T[:3, :3] @ rot_y(0.2), T[:3, 3] + [0.0, 0.03, 0.04])
    d, a = pose_error(T, U)
    assert d == pytest.approx(0.05) and a == pytest.approx(0.2)
    assert rotation_angle(T[:3, :3], U[:3, :3]) == pytest.approx(0.2)
