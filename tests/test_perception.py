"""HandleLocalizer on analytic scenes with known answers, every status, and bad input."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from romeo_sdk.errors import PerceptionInputError, RomeoError
from romeo_sdk.evaluation.handle_error import ground_truth_error
from romeo_sdk.geometry import make_T
from romeo_sdk.perception import HandleLocalizer, SeedLocalizer, Status, Track, make_localizer
from tests.synthetic import VGA, Box, Cylinder, Plane, door_pose, lever_scene, render


def _errors(est, T_true):
    assert est.ok, est.summary()
    return ground_truth_error(est, T_true)


@pytest.mark.parametrize("yaw,pitch,angle,standoff,radius,distance", [
    (0, 0, 180, 0.06, 0.010, 0.9),
    (30, 0, 0, 0.03, 0.008, 0.7),  # oblique, shallow stand-off, lever to the right
    (-35, 10, 180, 0.10, 0.0125, 1.2),  # the other way, deep stand-off, further
    (0, -20, 200, 0.05, 0.009, 0.5),  # from above-ish, lever turned 20 deg
])
def test_lever_pose_matches_the_analytic_answer(yaw, pitch, angle, standoff, radius, distance):
    shapes, T = lever_scene(door_pose(distance, yaw, pitch), angle, length=0.12, radius=radius, standoff=standoff)
    est = HandleLocalizer().localize(render(shapes, noise=0.0015))
    err = _errors(est, T)
    assert err["position_mm"] < 4.0
    assert err["axis_deg"] < 1.5
    assert err["normal_deg"] < 0.5
    assert est.length == pytest.approx(0.12, abs=0.006)
    assert est.standoff == pytest.approx(standoff, abs=0.005)
    assert est.grip_radius == pytest.approx(radius, abs=0.003)
    # the lever points toward the hinge: left in the image for 180 deg, right for 0
    assert est.hinge_side == ("left" if math.cos(math.radians(angle)) < 0 else "right")
    assert 0.5 < est.confidence <= 1.0


def test_box_section_lever_without_a_rose():
    """Not our procedural shape: a square bar, no rose; the axis end is told by the shaft."""
    shapes, T = lever_scene(door_pose(0.8, 15), 0, length=0.10, radius=0.009, standoff=0.05, rose=False,
                            box_grip=True)
    err = _errors(HandleLocalizer().localize(render(shapes, noise=0.0015)), T)
    assert err["position_mm"] < 6.0
    assert err["axis_deg"] < 2.0


def test_no_door_when_depth_is_all_nan():
    f = render([], noise=0.0)
    est = HandleLocalizer().localize(f)
    assert est.status is Status.NO_DOOR and "no valid depth" in est.reason


def test_no_door_when_the_only_plane_is_the_floor():
    # the camera looks horizontally (T_BASE_CAMERA); optical y is down, so a floor has normal -y
    floor = Plane(np.array([0.0, -1.0, 0.0]), 0.4)  # 40 cm below the camera
    est = HandleLocalizer().localize(render([floor]))
    assert est.status is Status.NO_DOOR and "floor-like" in est.reason


def test_no_door_when_seen_edge_on():
    shapes, _ = lever_scene(door_pose(1.0, 84), 180)
    est = HandleLocalizer().localize(render(shapes, noise=0.001))
    assert est.status is Status.NO_DOOR


def test_no_handle_on_a_bare_door_and_a_constant_frame():
    bare = render([Plane(np.array([0.0, 0.0, -1.0]), 1.0)], noise=0.0015)
    assert HandleLocalizer().localize(bare).status is Status.NO_HANDLE
    flat = render([Plane(np.array([0.0, 0.0, -1.0]), 1.0)])  # every pixel exactly 1.0 m
    assert float(np.nanstd(flat.depth)) == 0.0
    est = HandleLocalizer().localize(flat)
    assert est.status is Status.NO_HANDLE and "nothing protrudes" in est.reason


def test_no_handle_when_what_protrudes_is_not_handle_shaped():
    T = door_pose(0.9)
    z = T[:3, 2]
    door = Plane(z, -float(z @ T[:3, 3]))
    block = Box(T[:3, 3] + z * 0.05, T[:3, :3], np.array([0.08, 0.08, 0.05]))  # a 16 cm cube-ish box
    rail = Cylinder(T[:3, 3] + z * 0.05 + T[:3, 1] * 0.2, T[:3, 0], 0.01, 0.2)  # a 40 cm towel rail
    est = HandleLocalizer().localize(render([door, block, rail], noise=0.0015))
    assert est.status is Status.NO_HANDLE
    assert "none handle-shaped" in est.reason


def test_two_handles_are_ambiguous_never_a_guess():
    T = door_pose(1.0)
    a, _ = lever_scene(T, 180, axis_at=(0.0, -0.2))
    b, _ = lever_scene(T, 0, axis_at=(0.0, 0.2))
    est = HandleLocalizer().localize(render(a + b[1:], noise=0.0015))
    assert est.status is Status.AMBIGUOUS and est.candidates == 2
    assert est.T_camera_handle is None


def test_wrong_sized_frame_and_mismatched_intrinsics_are_clear_errors():
    shapes, _ = lever_scene(door_pose(), 180)
    f = render(shapes)
    loc = HandleLocalizer()
    odd = SimpleNamespace(**{**f.__dict__, "depth": f.depth[:100]})  # bypasses RGBDFrame's own check
    with pytest.raises(PerceptionInputError, match="intrinsics"):
        loc.localize(odd)
    bad_k = replace(VGA, cx=5000.0)
    with pytest.raises(PerceptionInputError, match="principal point"):
        loc.localize(SimpleNamespace(**{**f.__dict__, "intrinsics": bad_k}))
    with pytest.raises(PerceptionInputError, match="millimetres"):
        loc.localize(SimpleNamespace(**{**f.__dict__, "depth": (f.depth * 1000).astype(np.uint16)}))
    with pytest.raises(PerceptionInputError, match="non-empty"):
        loc.localize(SimpleNamespace(**{**f.__dict__, "depth": np.zeros((0, 0), np.float32)}))
    with pytest.raises(RomeoError, match="unknown perception method"):
        make_localizer("magic")


def test_garbage_depth_gets_a_status_not_an_exception():
    rng = np.random.default_rng(0)
    shapes, _ = lever_scene(door_pose(), 180)
    good = render(shapes)
    loc = HandleLocalizer()
    for i in range(12):
        d = rng.uniform(-1.0, 3.0, good.depth.shape).astype(np.float32)  # no structure at all
        if i % 3 == 1:
            d = good.depth.copy()
            d[rng.random(d.shape) < 0.5] = np.inf  # half the pixels infinite
        if i % 3 == 2:
            d = good.depth.copy()
            d[:, ::2] = -1.0  # every other column negative
        est = loc.localize(replace(good, depth=d, frame_id=i, stamp=0.1 * i))
        assert est.status in tuple(Status)
        assert (est.T_camera_handle is None) == (not est.ok)


def test_tracking_survives_a_hand_on_the_handle():
    T_door = door_pose(0.6, 10, -15)
    shapes, T = lever_scene(T_door, 180, length=0.12, standoff=0.06)
    loc = HandleLocalizer()
    for i in range(2):
        assert loc.localize(render(shapes, noise=0.0015, seed=i, stamp=0.05 * i, frame_id=i)).ok
    # a palm-sized box resting on the grip's free half, and a forearm leaving the view
    x, z = T[:3, 0], T[:3, 2]
    hand = Box(T[:3, 3] + x * 0.085 + z * 0.085, T[:3, :3], np.array([0.045, 0.05, 0.015]))
    arm = Cylinder(T[:3, 3] + x * 0.1 + z * 0.16 + T[:3, 1] * 0.15, T[:3, 1], 0.035, 0.15)
    errs = []
    for i in range(2, 8):
        est = loc.localize(render([*shapes, hand, arm], noise=0.0015, seed=i, stamp=0.05 * i, frame_id=i))
        assert est.ok and est.track in (Track.TRACKING, Track.COASTING), est.summary()
        errs.append(_errors(est, T)["position_mm"])
    assert max(errs) < 8.0
    # without a prior the merged hand + handle is not taken for a handle at a wrong place
    fresh = HandleLocalizer().localize(render([*shapes, hand, arm], noise=0.0015))
    assert not fresh.ok or _errors(fresh, T)["position_mm"] < 10.0


def test_track_follows_a_turning_lever_and_reports_its_angle():
    T_door = door_pose(0.7, 5)
    loc = HandleLocalizer()
    for i, ang in enumerate(np.linspace(180, 215, 15)):  # the free end goes down by 35 deg
        shapes, T = lever_scene(T_door, ang)
        est = loc.localize(render(shapes, noise=0.0015, seed=i, stamp=0.04 * i, frame_id=i))
        assert est.ok, est.summary()
    assert _errors(est, T)["axis_deg"] < 3.0


def test_lost_state_after_the_handle_disappears():
    shapes, _ = lever_scene(door_pose(0.8), 180)
    loc = HandleLocalizer()
    assert loc.localize(render(shapes, stamp=0.0)).ok
    door_only = shapes[:1]
    tracks = [loc.localize(render(door_only, stamp=0.05 * (i + 1), frame_id=i + 1)) for i in range(10)]
    assert tracks[0].ok and tracks[0].track is Track.COASTING  # briefly reports the track
    assert any(t.track is Track.LOST for t in tracks)
    assert tracks[-1].status is Status.NO_HANDLE


def test_same_frames_same_answers():
    shapes, _ = lever_scene(door_pose(0.9, 20), 0)
    frames = [render(shapes, noise=0.0015, seed=i, stamp=0.05 * i, frame_id=i) for i in range(4)]
    runs = []
    for _ in range(2):
        loc = HandleLocalizer()
        runs.append([loc.localize(f).T_camera_handle for f in frames])
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)


def test_head_motion_is_not_handle_motion():
    """The track lives in the base frame: a camera that moved (frame says so) keeps the handle still."""
    shapes, _ = lever_scene(door_pose(0.9), 180)
    loc = HandleLocalizer()
    f0 = render(shapes)
    T_base_handle = f0.T_base_camera @ loc.localize(f0).T_camera_handle
    # the head turns 5 deg: the scene seen from the new camera, and the frame's new camera pose
    from romeo_sdk.geometry import inv_T, rot_y

    T_cam0_cam1 = make_T(rot_y(math.radians(5)))
    T_cam1_cam0 = inv_T(T_cam0_cam1)
    moved, _ = lever_scene(T_cam1_cam0 @ door_pose(0.9), 180)
    f1 = render(moved, T_base_camera=f0.T_base_camera @ T_cam0_cam1, stamp=0.05, frame_id=1)
    e1 = loc.localize(f1)
    assert e1.track is Track.TRACKING
    assert np.linalg.norm((f1.T_base_camera @ e1.T_camera_handle)[:3, 3] - T_base_handle[:3, 3]) < 0.003


# --------------------------------------------------------------- the 2017 baseline
def test_seed_pipeline_finds_a_handle_inside_its_slab_and_misses_one_outside():
    inside, T = lever_scene(door_pose(0.8), 180, standoff=0.075 - 0.01)  # grip front at ~7.5 cm
    est = SeedLocalizer().localize(render(inside, noise=0.0015))
    assert est.ok and ground_truth_error(est, T)["axis_deg"] < 3.0
    shallow, _ = lever_scene(door_pose(0.8), 180, standoff=0.03)  # grip front at 4 cm: outside 5.5-9.5
    est = SeedLocalizer().localize(render(shallow, noise=0.0015))
    assert est.status is Status.NO_HANDLE and "slab" in est.reason
    assert HandleLocalizer().localize(render(shallow, noise=0.0015)).ok
