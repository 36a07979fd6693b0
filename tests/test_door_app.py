"""The door app end to end on PyBullet, with injected faults; judged from ground truth."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from apps.door_opening import DoorOpeningApp
from apps.door_opening.config import DoorAppConfig
from apps.door_opening.geometry import DoorGeometry, rotation_about_line
from apps.door_opening.tools.eval_door import door_for
from romeo_sdk import open_robot
from romeo_sdk.geometry import make_T, rot_x, rot_z
from romeo_sdk.world.door_spec import DoorSpec, HandleSpec, LatchSpec, RobotPlacement
from tests.conftest import eval_draw

REPO = Path(__file__).resolve().parents[1]


def door() -> DoorSpec:
    """A door the app opens (hinge on the robot's right; drawn once from DoorSpec.random's ranges)."""
    return DoorSpec(width=0.863, thickness=0.0434, hinge_side="right", hinge_damping=0.465, hinge_friction=0.34,
                    latch=LatchSpec(unlock_angle=0.504),
                    handle=HandleSpec(height=0.935, inset=0.070, lever_length=0.1226, grip_diameter=0.025,
                                      standoff=0.0989),
                    robot=RobotPlacement(forward=0.4608, lateral=0.0199, yaw=-0.0306), seed=109).validate()


def across(spec: DoorSpec) -> DoorSpec:
    """A left-hinge door where the robot stood before it had a left arm: the right hand pulling across
    the body (the placement ``DoorSpec.random`` drew for it then, from the same random numbers; ``spec``
    as drawn, before the eval stepped the robot clear of the swing).

    The app's mechanisms the tests below pin down were found there; ``RIGHT`` makes the app use that
    hand instead of the one on the hinge's side.
    """
    assert spec.hinge_side == "left" and spec.robot.shoulder == "left"
    r = spec.robot
    spec.robot = RobotPlacement(forward=r.forward - 0.06, lateral=0.21 - r.lateral,
                                yaw=-r.yaw - math.radians(20), shoulder="right")
    return spec.validate()


ROMEO = DoorAppConfig.for_robot("romeo")
RIGHT = ROMEO.with_overrides({"arm": "right_arm"})


def left_door() -> DoorSpec:
    """A hinge on the robot's left, whose lever the right hand cannot turn the full 50 deg (door 106 of
    ``romeo eval door --seed 0``, the right hand across); its latch gives at 32 deg."""
    return across(eval_draw(106))


def arm_rest_error(robot) -> float:
    """The worst joint of any arm off the rest posture."""
    rest = robot.profile.postures["rest"]
    return max(abs(q - rest.get(n, 0.0)) for arm in robot.arms.values()
               for n, q in zip(arm.joint_names, arm.state().position, strict=True))


# ------------------------------------------------------------------ geometry
def test_grasp_pose_puts_the_grip_in_the_grasp_region_across_the_fingers():
    T_bh = np.eye(4)
    T_bh[:3, :3] = np.column_stack([[0, 1.0, 0], [0, 0, -1.0], [-1.0, 0, 0]])  # lever +y, normal -x
    T_bh[:3, 3] = [0.5, -0.2, 0.9]
    d = DoorGeometry(T_bh, length=0.12, standoff=0.06, up=np.array([0, 0, 1.0]))
    c = np.array([0.01, 0.015, 0.0])
    for tilt, yaw in ((0.0, 0.0), (-0.5, 0.3), (0.4, -0.2)):
        T = d.grasp_pose(0.7, tilt, c, yaw)
        grip = d.grip_point(0.7)
        assert np.allclose(T[:3, :3] @ c + T[:3, 3], grip)
        # the grip runs along the tip's z within the yaw
        assert abs(T[:3, 2] @ d.lever_dir) == pytest.approx(math.cos(yaw), abs=1e-9)


def test_turn_moves_the_lever_end_down_and_swing_moves_the_handle_toward_the_robot():
    for lever in ([0, 1.0, 0], [0, -1.0, 0]):
        x = np.array(lever)
        n = np.array([-1.0, 0, 0])
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(n, x), n])
        T[:3, 3] = [0.5, 0.0, 1.0]
        d = DoorGeometry(T, 0.12, 0.06, np.array([0, 0, 1.0]))
        end = T[:3, 3] + 0.12 * x
        moved = d.turn(0.3) @ np.append(end, 1.0)
        assert moved[2] < end[2] - 0.03
        S = d.swing(0.2, 0.8)
        assert (S @ np.append(T[:3, 3], 1.0))[:3] @ n > T[:3, 3] @ n + 0.1  # toward the robot
        hinge = d.hinge_point(0.8)
        assert np.allclose((S @ np.append(hinge, 1.0))[:3], hinge)


def test_rotation_about_line_keeps_the_line():
    M = rotation_about_line(np.array([0, 0, 2.0]), np.array([1.0, 2.0, 0]), 0.7)
    assert np.allclose(M @ [1.0, 2.0, 5.0, 1.0], [1.0, 2.0, 5.0, 1.0])
    assert not np.allclose(M @ [0, 0, 0, 1.0], [0, 0, 0, 1.0])


def test_the_screw_axis_of_a_held_hands_motion_is_the_line_it_turned_about():
    from apps.door_opening.skills.held import screw_axis as _screw_axis

    n, c = np.array([0.1, -0.2, 0.97]), np.array([0.55, -0.12, 0.48])
    n /= np.linalg.norm(n)
    T0 = make_T(rot_x(0.3) @ rot_z(-1.1), [0.50, -0.05, 0.40])
    T1 = rotation_about_line(n, c, math.radians(6)) @ T0
    # a prior 6 mm off the line and 1 deg off its direction: the motion gives the line back
    prior_n = rot_x(math.radians(1.0)) @ n
    n_est, c_est = _screw_axis(T0, T1, prior_n, c + np.array([0.004, 0.0, 0.0]) + 0.05 * n)
    assert np.allclose(n_est, n, atol=1e-9)
    assert np.linalg.norm(np.cross(c_est - c, n)) < 1e-9  # on the line
    assert abs((c_est - c) @ n - 0.05) < 5e-3  # and where along it the prior was
    # no motion: the prior stands
    n_same, c_same = _screw_axis(T0, T0, prior_n, c)
    assert np.array_equal(n_same, prior_n) and np.array_equal(c_same, c)


# --------------------------------------------------------------- end to end
def test_opens_a_door_end_to_end_judged_by_ground_truth():
    from apps.door_opening.tools.eval_door import _judge_open, _Monitor

    with open_robot("pybullet", world=door(), seed=109) as robot:
        monitor = _Monitor(robot, robot.ground_truth)
        robot.clock.on_tick.append(monitor)
        res = DoorOpeningApp(robot).run()
        gt = robot.ground_truth
        judged = _judge_open(robot, monitor)
        assert res.success, res.one_line()
        assert [p.name for p in res.phases if p.outcome == "ok"][-3:] == ["pull", "release", "retract"]
        assert judged["success"], judged
        assert gt.hinge_angle() >= 0.35
        # the app's door angle is its own perception of the panel: within 1.5 deg of the hinge
        assert abs(res.door_angle_rad - gt.hinge_angle()) < math.radians(1.5)
        assert res.sim_time_s < 40


def _judged_run(index: int, close: bool = False):
    """Door ``index`` of ``romeo eval door --seed 0`` (no mesh handles), run by the app and judged."""
    from apps.door_opening.tools.eval_door import _judge_open, _Monitor

    spec = door_for(0, index, [])
    events: list[tuple[str, str, str]] = []
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        monitor = _Monitor(robot, robot.ground_truth)
        robot.clock.on_tick.append(monitor)
        res = DoorOpeningApp(robot, on_phase=lambda *e: events.append(e)).run(close=close)
        judged = _judge_open(robot, monitor)
        hinge = robot.ground_truth.hinge_angle()
    return res, judged, hinge, events


def _unlatched_at_once(res, judged, hinge, events) -> None:
    assert [p.outcome for p in res.phases if p.name == "unlatch"] == ["ok"], res.one_line()


def _let_back_further(res, judged, hinge, events) -> None:
    pull = next(p.detail for p in res.phases if p.name == "pull" and p.outcome == "ok")
    back, turned = (int(x) for x in re.search(r"lever let back (\d+) of (\d+) deg", pull).groups())
    assert turned - back <= 6, pull  # the first let-back stops 10 deg short of rest
    assert hinge >= 0.35


def _lever_let_back(res, judged, hinge, events) -> None:
    pull = next(p.detail for p in res.phases if p.name == "pull" and p.outcome == "ok")
    assert "lever let back" in pull, pull


# Doors of ``romeo eval door --seed 0`` (no mesh handles) that each once failed one way; each must open,
# judged by ground truth (no joint past its limit, no self-collision, the hand off the handle), and show
# the behaviour that fixed it. The history is in docs/tuning_log.md.
JUDGED = {
    # 0.97 m, the lever 3.4 cm off the door: turned along a path fixed from the perceived axis the hand
    # fell 25 mm behind and the wrist yaw went past its limit; turned about the axis its own motion shows
    "turn_about_the_hands_axis": (118, _unlatched_at_once),
    # 0.88 m, left hinge: the lever 10 deg short of rest lets the arm follow only to 19.7 deg
    "lever_let_back_further": (150, _let_back_further),
    # the turned-over right hand: letting the lever back, the door drove the wrist roll past its limit
    "lever_back_within_the_wrist": (63, _lever_let_back),
}


@pytest.mark.parametrize("case", list(JUDGED))
def test_doors_that_each_taught_a_fix_open_judged_by_ground_truth(case):
    index, check = JUDGED[case]
    res, judged, hinge, events = _judged_run(index)
    assert res.success and judged["success"], (res.one_line(), judged)
    assert not judged["limit_violations"] and not judged["self_collisions"], judged
    check(res, judged, hinge, events)


def test_a_panel_the_turned_camera_barely_sees_does_not_overrule_the_held_hand(monkeypatch):
    """Eval door 73 (0.97 m), as it once ran: by the end of the pull the trunk's turn had the camera on
    the floor, and the meter read -5.1 deg on 116 points with the door at 25 deg; the pull went on from
    there, and the retract, back at rest, read 0.5 deg and took the door for pushed shut. The camera now
    sees that panel; the meter is made to see it as it did then, from 17 deg of opening on. Run on door
    54 (whose meter also once read the frame's edge after the trunk's turn): since the grasp's press
    ends where the hand stalls, door 73's pull puts a wrist in its stop, a failure of its own."""
    from apps.door_opening.door_meter import DoorAngleMeter, DoorReading

    read = DoorAngleMeter.read

    def barely(self, frame, expect=None):
        if expect is not None and expect > math.radians(17):
            return DoorReading(True, math.radians(-5.1), None, 116)
        return read(self, frame, expect)

    monkeypatch.setattr(DoorAngleMeter, "read", barely)
    res, judged, hinge, events = _judged_run(54)
    assert res.success and judged["success"], (res.one_line(), judged)
    assert abs(res.door_angle_rad - hinge) < math.radians(3.5)
    assert any("barely seen" in d for _, e, d in events if e == "note"), events
    retract = next(d for p, e, d in events if p == "retract" and e == "ok")
    assert "not re-measured" in retract and "barely in view" in retract, retract


def test_a_left_hinge_door_is_opened_and_closed_by_the_left_hand_the_right_arm_never_moving():
    """The app takes the arm on the side of the hinge it perceives (door 18 of ``romeo eval door
    --seed 0``); the right hand, across the body, had followed its arc only to 19.4 deg."""
    from apps.door_opening.tools.eval_door import _judge_open, _Monitor

    spec = door_for(0, 18, [])
    assert spec.hinge_side == "left" and spec.robot.shoulder == "left"
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        monitor = _Monitor(robot, robot.ground_truth)
        robot.clock.on_tick.append(monitor)
        q_right = robot.right_arm.state().position
        res = DoorOpeningApp(robot).run(close=True)
        judged = _judge_open(robot, monitor)
        localize = next(p.detail for p in res.phases if p.name == "localize" and p.outcome == "ok")
        assert "hinge left" in localize and localize.endswith("left_arm"), localize
        assert res.success and res.close_success, res.one_line()
        assert judged["released"] and not judged["self_collisions"], judged
        gt = robot.ground_truth
        assert gt.hinge_angle() < 0.05 and gt.latched() and not gt.grasped()
        assert np.max(np.abs(robot.right_arm.state().position[:7] - q_right[:7])) < 0.01  # the right arm stayed
        assert arm_rest_error(robot) < 0.05
        # every arm within its limits: the fist's press once ran on into the latched door, and the
        # left wrist yaw, forced back, passed its limit
        assert not judged["limit_violations"], judged["limit_violations"]


def test_a_lever_the_arm_cannot_turn_all_the_way_is_turned_as_far_as_it_reaches_and_unlatches():
    # the right hand across the body on a left hinge (the left hand, which the app now takes there,
    # turns this lever all the way and opens the door)
    spec = left_door()
    latched: dict[str, bool] = {}
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        gt = robot.ground_truth

        def on_phase(name: str, event: str, detail: str) -> None:
            if event == "ok":
                latched[name] = gt.latched()

        res = DoorOpeningApp(robot, RIGHT, on_phase=on_phase).run()
        approach = next(p.detail for p in res.phases if p.name == "approach" and p.outcome == "ok")
        unlatch = next(p.detail for p in res.phases if p.name == "unlatch" and p.outcome == "ok")
        assert "the full turn is out of reach" in approach, approach
        turned = float(unlatch.split("lever turned ")[1].split(" deg")[0])
        assert 32 < turned < 45, unlatch  # past this latch's 32 deg, short of the full 50
        assert latched["grasp"] and not latched["unlatch"], latched
        assert res.failed_phase != "unlatch", res.one_line()


def test_a_lever_the_arm_cannot_turn_at_all_is_refused_before_the_arm_moves():
    # door 28 of ``romeo eval door --seed 0``: a left hinge, a short lever close to the door, the
    # usual hand only (the hand turned over grasps and turns this one, then cannot pull it across the body)
    spec = across(eval_draw(28))
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        q0 = robot.right_arm.state().position
        res = DoorOpeningApp(robot, RIGHT.with_overrides({"plan.flipped_tilts": []})).run()
        assert res.failed_phase == "approach" and "can turn the lever" in res.failure_reason, res.one_line()
        # the arm never set off for the door (an approach moves joints by a radian; this is the abort's settling)
        assert np.max(np.abs(robot.right_arm.state().position - q0)) < 0.05
        assert not robot.ground_truth.grasped()


def test_a_door_that_moved_but_outran_the_hand_is_not_reported_as_latched():
    # door 28 again, the right hand across the body, now turned over (the default): it grasps and
    # turns the lever, the door gives 3.5 deg, and the arm cannot follow it for the 3 cm tug
    spec = across(eval_draw(28))
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res = DoorOpeningApp(robot, RIGHT).run()
        gt = robot.ground_truth
        assert res.failed_phase == "pull", res.one_line()
        assert "latched" not in res.failure_reason and "the door moved to" in res.failure_reason, res.one_line()
        moved = math.radians(float(res.failure_reason.split("the door moved to ")[1].split(" deg")[0]))
        assert not gt.latched() and abs(moved - gt.hinge_angle()) < math.radians(1.0), res.one_line()


def test_a_lever_too_close_to_the_door_for_the_usual_hand_opens_with_the_hand_turned_over():
    spec = door_for(0, 183, [])  # door 183 of ``romeo eval door --seed 0``: stand-off 4.0 cm, hinge left
    assert spec.handle.standoff < 0.045 and spec.hinge_side == "left"
    usual_only = ROMEO.with_overrides({"plan.flipped_tilts": []})
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res = DoorOpeningApp(robot, usual_only).run()  # its fingers would meet the door, or miss the grip
        assert res.failed_phase == "approach" and "no hand orientation" in res.failure_reason, res.one_line()
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res = DoorOpeningApp(robot).run()  # the default plans the hand turned over when the usual one fails
        approach = next(p.detail for p in res.phases if p.name == "approach" and p.outcome == "ok")
        tilt = float(approach.split("hand tilt ")[1].split(" deg")[0])
        assert tilt <= -90, approach
        assert res.success, res.one_line()
        assert robot.ground_truth.hinge_angle() >= 0.35 and not robot.ground_truth.grasped()


def test_a_door_the_unturn_let_swing_back_is_pulled_from_where_it_is_now():
    # door 27 of ``romeo eval door --seed 0``: while the lever went back, the door swung from 4.1 to
    # 0.0 deg; the pull went on from 4.1 deg, its hand reading 4 deg ahead of the door, and it stopped
    # at 19.3 deg, reported as the end of the arm's reach
    spec = door_for(0, 27, [])
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res, hinge = run_noting_hinge(robot)
        assert res.success, res.one_line()
        assert hinge["pull"] >= math.radians(21), hinge


class _Arm:
    joint_names = ("A", "B")

    def __init__(self, q: list[float], v: list[float]) -> None:
        self.q, self.v = q, v

    def state(self):
        return SimpleNamespace(names=self.joint_names, position=np.array(self.q), velocity=np.array(self.v))


def _app_with(arm: _Arm) -> SimpleNamespace:
    """A context with just what ``back_driven`` reads: the arm, its QP's joint ranges, the configuration."""
    wbc = SimpleNamespace(joint_range=lambda j: (-1.0, 1.0))
    return SimpleNamespace(arm=SimpleNamespace(chain=arm, loop=SimpleNamespace(wbc=wbc)), cfg=ROMEO)


def test_a_joint_is_back_driven_when_it_runs_against_its_command_toward_a_near_limit():
    from apps.door_opening.skills.moves import back_driven

    cmd = SimpleNamespace(joint_names=("A", "B"), velocities=np.array([-0.99, 0.5]))
    ticks = ROMEO.backdrive.ticks
    # A, commanded down, runs up 0.1 rad from its upper limit: back-driven from the ticks'th tick on
    app, against = _app_with(_Arm([0.9, 0.0], [0.4, 0.5])), {}
    seen = [back_driven(app, cmd, against, 0.35) for _ in range(ticks)]
    assert seen == [""] * (ticks - 1) + ["A"]
    # the same, far from the limit it runs toward: harmless to its limits
    app, against = _app_with(_Arm([-0.5, 0.0], [0.4, 0.5])), {}
    assert all(back_driven(app, cmd, against, 0.35) == "" for _ in range(ticks + 2))
    # running with its command, or too slowly against it: not back-driven; a break restarts the count
    app, against = _app_with(_Arm([0.9, 0.9], [-0.5, 0.05])), {}
    assert all(back_driven(app, cmd, against, 0.35) == "" for _ in range(ticks + 2))
    arm = _Arm([0.9, 0.0], [0.4, 0.5])
    app, against = _app_with(arm), {}
    back_driven(app, cmd, against, 0.35)
    arm.v = [0.0, 0.5]
    back_driven(app, cmd, against, 0.35)
    arm.v = [0.4, 0.5]
    assert [back_driven(app, cmd, against, 0.35) for _ in range(ticks)][-1] == "A"


def test_after_the_retract_the_head_looks_at_the_swung_panel_before_it_measures_the_door_again():
    # door 103 of ``romeo eval door --seed 0``: the trunk turned 40 deg with the pull, so back at rest
    # the look posture showed only the floor, and 99 floor points read as a door at -17 deg
    spec = door_for(0, 103, [])
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res = DoorOpeningApp(robot).run()
        retract = next(p.detail for p in res.phases if p.name == "retract")
        assert res.success, res.one_line()
        assert "door still at" in retract, retract
        measured = math.radians(float(retract.split("door still at ")[1].split(" deg")[0]))
        assert abs(measured - robot.ground_truth.hinge_angle()) < math.radians(1.5), retract


def run_noting_hinge(robot):
    """Run the app on ``robot``; also return the true hinge angle at the end of each phase that ended ok."""
    gt, hinge = robot.ground_truth, {}

    def on_phase(name: str, event: str, detail: str) -> None:
        if event == "ok":
            hinge[name] = gt.hinge_angle()

    return DoorOpeningApp(robot, on_phase=on_phase).run(), hinge


def test_a_door_a_metre_wide_opens_and_the_arm_gets_back_to_rest():
    # door 55 of ``romeo eval door --seed 0``, 0.999 m wide: where DoorSpec.random put the robot, the door
    # opened to 0.41 rad went through its resting arm, and the retract found no way to rest; standing
    # clear of the swing (``stand_clear``, 4.7 cm further back), the door opens and the arm rests
    from apps.door_opening.tools.eval_door import _judge_open, _Monitor

    spec = door_for(0, 55, [])
    assert spec.width > 0.99
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        monitor = _Monitor(robot, robot.ground_truth)
        robot.clock.on_tick.append(monitor)
        res = DoorOpeningApp(robot).run()
        judged = _judge_open(robot, monitor)
        assert res.success and judged["success"], (res.one_line(), judged)
        assert arm_rest_error(robot) < 0.05


def test_backing_off_and_going_to_rest_leave_the_door_where_the_pull_left_it():
    # door 37 of ``romeo eval door --seed 0``: a point-to-point retreat wandered at the edge of the
    # reach and a finger knocked the door from 22.8 to 18.3 deg, below the 20 deg an opening needs
    spec = door_for(0, 37, [])
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res, hinge = run_noting_hinge(robot)
        assert res.success, res.one_line()
        assert abs(hinge["retract"] - hinge["release"]) < math.radians(0.5), hinge
        assert arm_rest_error(robot) < 0.05


def test_where_the_open_fingers_would_sweep_the_panel_the_hand_goes_to_rest_as_a_fist_off_the_lever():
    # door 5 of ``romeo eval door --seed 0``: every way to rest brings the pre-shaped fingers within
    # the margin of the panel. On door 101, where the first fist was found, a fist closed with the
    # lever still in its grasp region took hold of it again and dragged the door from 23 to 14 deg;
    # since the lever goes back only partly, that door ends its pull where the open hand finds a way
    spec = door_for(0, 5, [])
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        res, hinge = run_noting_hinge(robot)
        retract = next(p.detail for p in res.phases if p.name == "retract")
        assert res.success, res.one_line()
        assert "as a fist" in retract, retract
        assert not robot.ground_truth.grasped() and arm_rest_error(robot) < 0.05
        assert abs(hinge["retract"] - hinge["release"]) < math.radians(0.5), hinge


def test_where_the_open_doors_handle_is_out_of_reach_the_fist_presses_the_door_shut():
    # door 9 of ``romeo eval door --seed 0``: the way to the handle on the open door would enter the panel
    spec = door_for(0, 9, [])
    hinge: dict[str, float] = {}
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        gt = robot.ground_truth

        def on_phase(name: str, event: str, detail: str) -> None:
            hinge[f"{name} {event}"] = gt.hinge_angle()

        res = DoorOpeningApp(robot, on_phase=on_phase).run(close=True)
        grasp = next(p.detail for p in res.phases if p.name == "close_grasp" and p.outcome == "ok")
        push = next(p.detail for p in res.phases if p.name == "push" and p.outcome == "ok")
        assert res.success and res.close_success, res.one_line()
        assert "the fist presses" in grasp and "pressed shut" in push, (grasp, push)
        # the approach to the open door did not knock it shut on the way
        assert abs(hinge["close_approach ok"] - hinge["retract ok"]) < math.radians(1.0), hinge
        assert gt.hinge_angle() < 0.05 and gt.latched() and not gt.grasped()
        assert arm_rest_error(robot) < 0.05


def test_a_missed_grasp_on_the_open_door_is_retried_and_the_door_closed():
    # door 6 of ``romeo eval door --seed 0``: its open door's handle is in reach (on ``door()`` the
    # pre-grasp there would enter the panel, and the fist presses the door shut instead)
    spec = door_for(0, 6, [])
    state = {"missed": False}
    with open_robot("pybullet", world=spec, seed=int(spec.seed)) as robot:
        hw = robot.hardware

        def miss(phase: str) -> None:
            if phase == "close_grasp" and not state["missed"]:
                hw._update_grasp = lambda: None  # the first close closes on nothing (mock fault)
                state["missed"] = True
            elif state["missed"] and phase == "close_approach":
                hw.__dict__.pop("_update_grasp", None)

        res = DoorOpeningApp(robot, on_tick=miss).run(close=True)
        gt = robot.ground_truth
        retries = [p.name for p in res.phases if p.outcome == "retry"]
        assert retries == ["close_grasp"], res.one_line()
        # the retry plans on the handle where the door is, not swung a second time
        assert res.close_success, res.one_line()
        assert gt.hinge_angle() < 0.05 and gt.latched()
        assert not gt.grasped()


def test_hidden_handle_aborts_with_a_reason_and_the_arm_never_moves():
    spec = door()
    spec.handle = replace(spec.handle, kind="none")
    with open_robot("pybullet", world=spec, seed=1) as robot:
        q0 = robot.right_arm.state().position.copy()
        res = DoorOpeningApp(robot).run()
        assert not res.success
        assert res.failed_phase == "localize"
        assert "no handle" in res.failure_reason
        assert np.max(np.abs(robot.right_arm.state().position - q0)) < 0.01
        assert arm_rest_error(robot) < 0.05


def test_grasp_slipping_during_the_unlatch_is_detected_and_retried():
    state = {"slipped": False, "n": 0}
    with open_robot("pybullet", world=door(), seed=109) as robot:
        hw = robot.hardware

        def slip(phase: str) -> None:
            if phase == "unlatch" and not state["slipped"]:
                state["n"] += 1
                if state["n"] == 40 and hw.grasp_cid is not None:  # 0.4 s into the turn: the grip slips out
                    hw._release()
                    hw._update_grasp = lambda: None  # and stays out (mock hardware fault)
                    state["slipped"] = True
            elif state["slipped"] and phase in ("over", "grasp"):
                hw.__dict__.pop("_update_grasp", None)  # the fault clears: the retry can grasp again

        res = DoorOpeningApp(robot, on_tick=slip).run()
        assert state["slipped"]
        retries = [p for p in res.phases if p.outcome == "retry"]
        assert retries, res.one_line()
        assert retries[0].name == "unlatch" and "grasp lost" in retries[0].detail
        assert res.success, res.one_line()  # the retry re-grasps and opens the door
        assert robot.ground_truth.hinge_angle() >= 0.35


def test_locked_door_aborts_cleanly_without_dragging_on_the_lock():
    spec = door()
    spec.latch = replace(spec.latch, locked=True)
    with open_robot("pybullet", world=spec, seed=109) as robot:
        gt = robot.ground_truth
        res = DoorOpeningApp(robot).run()
        assert not res.success
        assert "latched or locked" in res.failure_reason
        pulls = [p for p in res.phases if p.name == "pull"]
        assert len(pulls) == 1  # the lever was turned all the way: no second try against a lock
        assert pulls[0].sim_time_s < 2.0  # a tug, not a drag
        assert gt.hinge_angle() < 0.01 and gt.latched()
        assert not gt.grasped()


def test_killed_mid_pull_the_watchdog_stops_the_arm():
    class Killed(BaseException):
        pass

    state = {"n": 0}
    with open_robot("pybullet", world=door(), seed=109) as robot:
        hw = robot.hardware
        names = robot.right_arm.joint_names

        def kill(phase: str) -> None:
            if phase == "pull":
                state["n"] += 1
                if state["n"] == 150:  # mid-pull: the app dies, no more commands
                    state["moving"] = any(hw.v_cmd.get(n, 0.0) != 0.0 for n in names)
                    raise Killed

        with pytest.raises(Killed):
            DoorOpeningApp(robot, on_tick=kill).run()
        assert state["moving"]
        watchdog = robot.profile.control.watchdog_timeout
        robot.clock.sleep(watchdog + 0.05)  # time goes on on the robot; nobody commands
        assert all(hw.v_cmd.get(n, 0.0) == 0.0 for n in names)
        q1 = robot.right_arm.state().position.copy()
        robot.clock.sleep(0.5)
        assert np.max(np.abs(robot.right_arm.state().position - q1)) < 0.01


def test_cli_door_writes_the_episode_json_and_exits_by_outcome(tmp_path):
    from romeo_sdk.cli.main import main

    spec_path = tmp_path / "door.json"
    spec = door()
    spec.handle = replace(spec.handle, kind="none")
    spec.save(spec_path)
    out = tmp_path / "ep.json"
    assert main(["door", "--door", str(spec_path), "--json", str(out)]) == 1
    import json

    data = json.loads(out.read_text())
    assert data["success"] is False and data["failure_reason"]
    assert {"phases", "sim_time_s", "wall_time_s", "door_angle_rad"} <= set(data)
    assert data["phases"][0]["name"] == "look" and "wall_time_s" in data["phases"][0]
