"""The door plane's RANSAC: one answer per cloud and seed, however busy the machine, and the right plane."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from romeo_sdk.perception import plane
from tests.synthetic import VGA, Plane, door_pose, render

# the module fixture is built once: every test of this file runs in one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("plane")

THRESHOLD, ITERATIONS = 0.01, 200


def _scene(yaw_deg: float = 25.0, noise: float = 0.0015, seed: int = 0):
    """A door 1.1 m away seen 25 deg off its normal, the floor below it: (points, door normal, door d)."""
    T = door_pose(1.1, yaw_deg)
    n_door = T[:3, 2]
    door = Plane(n_door, -float(n_door @ T[:3, 3]))
    floor = Plane(np.array([0.0, -1.0, 0.0]), 0.35)  # 35 cm below the camera (optical y is down)
    frame = render([door, floor], noise=noise, seed=seed)
    pts = plane.sample_points(frame.depth, VGA, 8)
    return pts, n_door, door.d


def _answer(pts: np.ndarray, seed: int = 0) -> list[tuple[bytes, float, int]]:
    return [(n.tobytes(), d, c) for n, d, c in plane.ransac_planes(pts, THRESHOLD, ITERATIONS, seed)]


def _busy(stop: threading.Event) -> None:
    """Numpy work on another thread, bounded in time: a loaded machine for the call under test."""
    a = np.random.default_rng(1).normal(size=(300, 300))
    end = time.monotonic() + 60.0
    while not stop.is_set() and time.monotonic() < end:
        a = np.tanh(a @ a.T / 300.0)


@pytest.fixture(scope="module")
def door_view():
    """A first view of door 3, the camera aimed at the handle in PyBullet, with the simulator's door plane."""
    from romeo_sdk.bench_plane import look_view
    from romeo_sdk.world.door_spec import DoorSpec

    view = look_view(DoorSpec.random(3), seed=3)
    return view.points, view.normal, view.d


def test_fifty_calls_on_a_door_view_with_one_seed_give_one_answer_beside_busy_threads(door_view):
    """open3d 0.20's seeded segment_plane gave 5 to 7 answers in 50 calls on this view."""
    pts, n_true, d_true = door_view
    stop = threading.Event()
    workers = [threading.Thread(target=_busy, args=(stop,), daemon=True) for _ in range(2)]
    for w in workers:
        w.start()
    try:
        answers = {tuple(_answer(pts)) for _ in range(50)}
    finally:
        stop.set()
        for w in workers:
            w.join(timeout=5.0)
    assert len(answers) == 1
    # and it is the door, as the simulator has it
    n, d, count = next(iter(plane.ransac_planes(pts, THRESHOLD, ITERATIONS, 0)))
    assert math.degrees(math.acos(min(1.0, abs(float(n @ n_true))))) < 0.5
    assert abs(abs(d) - abs(d_true)) < 0.005
    assert count > 0.3 * len(pts)


def test_the_answer_depends_on_the_points_not_on_how_they_are_held(door_view):
    pts = door_view[0]
    copy = np.array(pts[::-1][::-1], order="F")  # the same values in another buffer and layout
    assert _answer(copy) == _answer(pts)


@pytest.mark.parametrize("seed", range(6))
def test_the_door_is_found_and_refined_to_its_true_plane(seed):
    pts, n_true, d_true = _scene(noise=0.0015, seed=seed)
    up = np.array([0.0, -1.0, 0.0])  # base z in the optical frame of a camera looking ahead
    found = plane.ransac_planes(pts, THRESHOLD, ITERATIONS, seed)
    doors = [(n, d, c) for n, d, c in found if plane.is_vertical(n, up, 25)]
    assert doors, "no vertical plane found"
    n, d, count = doors[0]
    sign = 1.0 if n @ n_true > 0 else -1.0
    assert math.degrees(math.acos(min(1.0, abs(float(n @ n_true))))) < 0.3
    assert abs(sign * d - d_true) < 0.003
    assert count > 0.3 * len(pts)
    assert d > 0  # the normal points toward the camera


def test_the_floor_is_found_too_and_planes_come_by_decreasing_support():
    pts, _, _ = _scene()
    found = list(plane.ransac_planes(pts, THRESHOLD, ITERATIONS, 0))
    counts = [c for _, _, c in found]
    assert len(found) >= 2 and counts == sorted(counts, reverse=True)
    floor = [n for n, _, _ in found if abs(n[1]) > 0.99]
    assert floor, "the floor (normal along optical y) was not among the planes"


def test_no_plane_from_too_few_or_collinear_points():
    rng = np.random.default_rng(0)
    assert plane.ransac_plane(np.zeros((2, 3)), THRESHOLD, ITERATIONS, rng) is None
    line = np.outer(np.linspace(0.0, 1.0, 200), [1.0, 2.0, 3.0])
    assert plane.ransac_plane(line, THRESHOLD, ITERATIONS, rng) is None
    assert list(plane.ransac_planes(line, THRESHOLD, ITERATIONS, 0)) == []
