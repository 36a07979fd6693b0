"""The SE(3) filter: geodesic blending, gating, coasting and the lost state."""

from __future__ import annotations

import math

import numpy as np

from romeo_sdk.geometry import make_T, rot_z
from romeo_sdk.perception.estimate import Track
from romeo_sdk.perception.se3_filter import SE3Filter, SE3FilterConfig, rotation_angle


def test_converges_to_a_steady_measurement_along_the_geodesic():
    f = SE3Filter()
    assert f.update(make_T(), 0.0) is Track.NEW
    target = make_T(rot_z(math.radians(20)), [0.02, 0.0, 0.0])
    for i in range(1, 30):
        assert f.update(target, 0.02 * i) is Track.TRACKING
        R = f.T[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)  # always a rotation
        assert abs(R[2, 2] - 1) < 1e-12  # stays on the z rotation between the two: no Euler wander
    assert np.linalg.norm(f.T[:3, 3] - target[:3, 3]) < 1e-4
    assert rotation_angle(f.T[:3, :3], target[:3, :3]) < 1e-4


def test_blends_across_the_pi_wrap_that_breaks_euler_filters():
    f = SE3Filter(SE3FilterConfig(gate_rotation=math.radians(30)))
    f.update(make_T(rot_z(math.radians(179))), 0.0)
    f.update(make_T(rot_z(math.radians(-179))), 0.05)  # 2 deg away, not 358
    yaw = math.degrees(math.atan2(f.T[1, 0], f.T[0, 0]))
    assert abs(abs(yaw) - 180) < 2.0


def test_gate_rejects_far_measurements():
    f = SE3Filter(SE3FilterConfig(gate_position=0.04))
    f.update(make_T(), 0.0)
    assert f.gate(make_T(p=[0.03, 0, 0]))[0]
    ok, dp, _ = f.gate(make_T(p=[0.10, 0, 0]))
    assert not ok and abs(dp - 0.10) < 1e-12


def test_coasts_then_loses_the_track_by_frames_or_time():
    cfg = SE3FilterConfig(lost_after_frames=3, lost_after_s=10.0)
    f = SE3Filter(cfg)
    f.update(make_T(), 0.0)
    assert [f.miss(0.01 * i) for i in range(1, 4)] == [Track.COASTING, Track.COASTING, Track.LOST]
    assert not f.active
    f = SE3Filter(SE3FilterConfig(lost_after_frames=100, lost_after_s=0.5))
    f.update(make_T(), 0.0)
    assert f.miss(0.4) is Track.COASTING and f.miss(0.6) is Track.LOST


def test_occlusion_excuses_misses_for_longer():
    f = SE3Filter(SE3FilterConfig(lost_after_frames=2, lost_after_s=0.5, lost_after_occluded_s=3.0))
    f.update(make_T(), 0.0)
    assert all(f.miss(0.1 * i, occluded=True) is Track.COASTING for i in range(1, 25))
    assert f.miss(3.5, occluded=True) is Track.LOST
