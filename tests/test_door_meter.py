"""The door-angle meter on analytic depth images whose panel angle is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apps.door_opening.door_meter import DoorAngleMeter, DoorMeterConfig
from apps.door_opening.geometry import DoorGeometry
from romeo_sdk.geometry import make_T, rot_z
from tests.synthetic import Box, render

# the camera 1.4 m up, looking along base x; the door 0.9 m ahead, its hinge on the robot's left
T_BASE_CAMERA = make_T(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.0, 0.0, 1.4])
AXIS = np.array([0.9, -0.05, 1.3])  # the handle's rotation axis at the door face
RADIUS = 0.75  # m, handle axis to hinge
HINGE = AXIS + np.array([0.0, RADIUS, 0.0])
UP = np.array([0.0, 0.0, 1.0])
# the handle frame: x along the lever toward the hinge, z the door normal toward the robot
DOOR = DoorGeometry(make_T(np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]), AXIS),
                    length=0.12, standoff=0.06, up=UP)


def _in_camera(c_base: np.ndarray, R_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    T = np.linalg.inv(T_BASE_CAMERA)
    return T[:3, :3] @ c_base + T[:3, 3], T[:3, :3] @ R_base


def panel(angle: float) -> Box:
    """The door leaf swung ``angle`` rad toward the robot about its hinge."""
    R = rot_z(-angle)  # about up; the leaf runs from the hinge along -y when shut, its face at x = 0.9
    centre = HINGE + R @ np.array([0.02, -0.45, 0.0])
    return Box(*_in_camera(centre, R), np.array([0.02, 0.45, 1.0]))


def slab(start: np.ndarray, end: np.ndarray, tall: float) -> Box:
    """An upright slab from ``start`` to ``end`` (base frame, level), ``tall`` m high: an arm in the way.

    Seen from above its face is a line, as the panel's is.
    """
    d = (end - start) / np.linalg.norm(end - start)
    side = np.cross(UP, d)
    R = np.column_stack([d, side, UP])
    return Box(*_in_camera((start + end) / 2, R), np.array([np.linalg.norm(end - start) / 2, 0.01, tall / 2]))


def uh(u: float, h: float, z: float = 0.0) -> np.ndarray:
    """A point at ``u`` toward the hinge and ``h`` out of the shut door from the handle axis (base frame)."""
    return AXIS + DOOR.toward_hinge * u + DOOR.normal * h + UP * z


def read(shapes, expect: float | None = None):
    return DoorAngleMeter(DOOR).read(render(shapes, T_base_camera=T_BASE_CAMERA), expect)


@pytest.mark.parametrize("angle", [0.0, 0.2, 0.41])
def test_the_meter_reads_the_panel_angle_and_the_hinge_distance(angle):
    r = read([panel(angle)])
    assert r.ok, r.reason
    assert abs(r.angle - angle) < math.radians(0.5)
    if angle > 0.1:
        assert abs(r.hinge_radius - RADIUS) < 0.03


def test_a_line_no_swinging_panel_can_make_is_never_read():
    # the arm rising from the hand toward the shoulder, in front of the panel: its line is that
    # of a door "open" -35 deg, and it holds more points than the panel it hides
    arm = slab(uh(0.05, 0.10), uh(0.40, 0.35), 0.5)
    anything = DoorMeterConfig(angle_range=(-math.pi / 2, math.pi / 2), radius_range=(-np.inf, np.inf))
    fooled = DoorAngleMeter(DOOR, anything).read(render([panel(0.41), arm], T_base_camera=T_BASE_CAMERA))
    assert fooled.ok and fooled.angle < -0.5, "the scene must fool a meter that takes any line"
    r = read([panel(0.41), arm])
    assert r.ok and abs(r.angle - 0.41) < math.radians(1.0)


def test_the_held_hand_finds_the_panel_an_arm_outnumbers_but_is_not_simply_agreed_with():
    angle, arm_angle, arm_radius = 0.41, 0.25, 1.5
    # an arm along a line a door 14 deg open would make, in front of the panel (as on eval door 168)
    arm = slab(uh(0.04, (arm_radius - 0.04) * math.tan(arm_angle), -0.05),
               uh(0.40, (arm_radius - 0.40) * math.tan(arm_angle), -0.05), 0.2)
    alone = read([panel(angle), arm])
    assert alone.ok and abs(alone.angle - arm_angle) < math.radians(1.0), "the scene must fool the meter alone"
    hinted = read([panel(angle), arm], expect=angle + 0.02)
    assert hinted.ok and abs(hinted.angle - angle) < math.radians(0.5)
    # a hint where no panel is (a hand that slipped on the grip): the meter reads what it sees
    wrong = read([panel(angle), arm], expect=angle + 0.4)
    assert wrong.ok and wrong.angle == alone.angle
