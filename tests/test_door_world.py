"""The PyBullet door world: DoorSpec data, latch, handle spring, mesh handles and the grasp rule.

These reach into the simulator (robot.hardware) to set up situations; apps never do.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.errors import DoorSpecError
from romeo_sdk.geometry import R_to_quat, inv_T, make_T, pose_to_T
from romeo_sdk.world.door_spec import DoorSpec, RobotPlacement
from tests.conftest import SHARED_HANDLES, eval_draw, mesh_handle_dirs


def test_doorspec_json_round_trip_and_random_ranges(tmp_path):
    for seed in range(20):
        s = DoorSpec.random(seed, mesh_handle_dirs=mesh_handle_dirs())
        assert 0.7 <= s.width <= 1.0
        assert 25 <= math.degrees(s.latch.unlock_angle) <= 45
        assert 0.09 <= s.handle.lever_length <= 0.15 and 0.03 <= s.handle.standoff <= 0.10
        s.save(tmp_path / "d.json")
        assert DoorSpec.load(tmp_path / "d.json") == s
    assert DoorSpec.random(4) == DoorSpec.random(4)
    assert DoorSpec.random(4) != DoorSpec.random(5)


def test_the_robot_stands_at_the_hinge_sides_shoulder_in_mirror_image_placements():
    sides = set()
    for seed in range(40):
        s = DoorSpec.random(seed)
        r, sides = s.robot, sides | {s.hinge_side}
        assert r.shoulder == s.hinge_side  # the arm on the hinge's side pulls the arc away from the body
        assert 0.44 <= r.forward <= 0.48 and abs(math.degrees(r.yaw)) <= 3
        mirrored = r.lateral if s.hinge_side == "right" else -r.lateral  # lateral is to the robot's right
        assert -0.02 <= mirrored <= 0.04
    assert sides == {"left", "right"}
    bad = DoorSpec.random(0).to_dict()
    bad["robot"]["shoulder"] = "middle"
    with pytest.raises(DoorSpecError, match=r"robot\.shoulder must be left\|right"):
        DoorSpec.from_dict(bad)


def test_a_wide_door_swung_open_meets_the_robot_at_rest_until_it_stands_clear():
    from apps.door_opening.tools.stance import SWING_ANGLE, SWING_MARGIN, stand_clear

    wide = eval_draw(17)  # 0.96 m wide: opened to 0.41 rad its panel went through the resting wrist
    with open_robot("pybullet", world=wide, seed=0) as robot:
        gt = robot.ground_truth
        assert gt.swing_clearance(0.0) > 0.2  # shut, the door is well ahead of the robot
        assert gt.swing_clearance(0.35) < 0.0 and gt.swing_clearance(SWING_ANGLE) < 0.0
        assert gt.hinge_angle() == 0.0  # the query put the door back
        robot.clock.sleep(0.2)
        assert abs(gt.hinge_angle()) < 1e-6
    clear = stand_clear(wide)
    r0, r1 = wide.robot, clear.robot
    assert r1.forward > r0.forward + 0.03 and (r1.lateral, r1.yaw, r1.shoulder) == (r0.lateral, r0.yaw, r0.shoulder)
    assert clear.width == wide.width and clear.handle == wide.handle
    with open_robot("pybullet", world=clear, seed=0) as robot:
        gap = robot.ground_truth.swing_clearance(SWING_ANGLE)
        assert SWING_MARGIN <= gap < SWING_MARGIN + 0.01  # stepped back as far as needed, no further
    narrow = eval_draw(27)  # 0.71 m: the open panel stays 9 cm off the robot
    assert stand_clear(narrow) == narrow
    with pytest.raises(DoorSpecError, match=r"stepping back \(at most 20 cm\) did not clear it"):
        stand_clear(narrow, margin=1.0)  # no step back keeps a door a metre off


def test_shared_mesh_handles_are_present():
    """Without them the mesh-handle cases below would silently not run."""
    if not SHARED_HANDLES.is_dir():
        pytest.skip(f"no mesh handles at {SHARED_HANDLES} (set ROMEO_HANDLES)")
    assert len(mesh_handle_dirs()) == 2


def _turn_and_pull(robot, turn: float, pull_torque: float = 6.0, seconds: float = 1.5):
    """Drive the handle to ``turn`` and push the door open with a hinge torque."""
    hw = robot.hardware
    p, w = hw.p, hw.world
    for _ in range(int(seconds / 0.01)):
        p.setJointMotorControl2(w.door, w.HANDLE, p.POSITION_CONTROL, targetPosition=turn, force=20)
        robot.clock.sleep(0.005)
        # the latch/friction motor holds the hinge; an external force at the handle pulls on it
        T = w.T_world_handle_link()
        p.applyExternalForce(w.door, w.HINGE, [pull_torque / 0.5, 0, 0], T[:3, 3].tolist(), p.WORLD_FRAME)
        robot.clock.sleep(0.005)


def _handle_specs():
    out = [DoorSpec.random(2)]
    for d in mesh_handle_dirs():
        s = DoorSpec.random(2)
        s.handle.kind, s.handle.mesh_dir = "mesh", str(d)
        out.append(s.validate())
    return out


@pytest.mark.parametrize("spec", _handle_specs(), ids=lambda s: s.handle.kind + ":" + s.handle.mesh_dir[-10:])
def test_latch_holds_until_the_handle_turns(spec):
    with open_robot("pybullet", world=spec, seed=0) as robot:
        gt = robot.ground_truth
        assert gt.latched()
        _turn_and_pull(robot, turn=spec.latch.unlock_angle * 0.6)  # not far enough
        assert gt.latched() and gt.hinge_angle() < 0.01
        _turn_and_pull(robot, turn=spec.latch.unlock_angle + 0.1)
        assert gt.handle_angle() >= spec.latch.unlock_angle
        assert not gt.latched()
        assert gt.hinge_angle() > 0.05  # the door opened toward the robot
        # the handle frame: z is the door normal toward the robot, x along the lever
        T = gt.T_base_handle()
        assert T[:3, 2] @ np.array([-1.0, 0, 0]) > 0.5  # the normal faces the robot (-x_base)
        # release the handle: the spring returns it to rest
        p, w = robot.hardware.p, robot.hardware.world
        p.setJointMotorControl2(w.door, w.HANDLE, p.VELOCITY_CONTROL, targetVelocity=0, force=0)
        robot.clock.sleep(1.0)
        assert gt.handle_angle() < 0.05


def test_door_relatches_when_closed():
    spec = DoorSpec.random(6)
    with open_robot("pybullet", world=spec, seed=0) as robot:
        gt = robot.ground_truth
        _turn_and_pull(robot, turn=spec.latch.unlock_angle + 0.1)
        assert not gt.latched() and gt.hinge_angle() > 0.05
        p, w = robot.hardware.p, robot.hardware.world
        p.setJointMotorControl2(w.door, w.HANDLE, p.VELOCITY_CONTROL, targetVelocity=0, force=0)
        for _ in range(300):  # push it shut
            p.setJointMotorControl2(w.door, w.HINGE, p.VELOCITY_CONTROL, targetVelocity=-1.0, force=30)
            if w.latched:
                break
            robot.clock.sleep(0.01)
        assert gt.latched() and gt.hinge_angle() < 0.02


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation taking unit vector a onto unit vector b."""
    v, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(v) < 1e-9:
        return np.eye(3) if c > 0 else -np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def _place_grip_in_hand(robot, arm: str = "right_arm") -> None:
    """Move the whole door (collisions with the robot off) so the grip runs through
    the grasp region along the grasp axis: a test fixture, not something apps can do."""
    hw = robot.hardware
    p, w = hw.p, hw.world
    for link in range(-1, p.getNumJoints(hw.robot)):
        for dl in (-1, w.HINGE, w.HANDLE):
            p.setCollisionFilterPair(hw.robot, w.door, link, dl, 0)
    for j in (w.HINGE, w.HANDLE):
        p.resetJointState(w.door, j, 0.0, 0.0)
    p.changeDynamics(w.door, w.HINGE, mass=0.0)  # a fixture door: no sagging on its tilted hinge
    g = robot.profile.grippers[robot.profile.hand_of(arm)]
    T_world_tip = hw.T_world_base @ robot.ground_truth.T_base_hand(arm)
    a, b = w.grip_segment_world()
    goal_mid = T_world_tip[:3, :3] @ np.asarray(g.grasp_region_center) + T_world_tip[:3, 3]
    goal_dir = T_world_tip[:3, :3] @ np.asarray(g.grasp_axis)
    R = _align((b - a) / np.linalg.norm(b - a), goal_dir / np.linalg.norm(goal_dir))
    T_door = pose_to_T(*p.getBasePositionAndOrientation(w.door))
    T_new = make_T(p=goal_mid) @ make_T(R) @ make_T(p=-(a + b) / 2) @ T_door
    p.resetBasePositionAndOrientation(w.door, T_new[:3, 3].tolist(), R_to_quat(T_new[:3, :3]).tolist())


def _nudge_grip_to_region(robot, arm: str = "right_arm") -> None:
    hw = robot.hardware
    p, w = hw.p, hw.world
    g = robot.profile.grippers[robot.profile.hand_of(arm)]
    T_world_tip = hw.T_world_base @ robot.ground_truth.T_base_hand(arm)
    goal = T_world_tip[:3, :3] @ np.asarray(g.grasp_region_center) + T_world_tip[:3, 3]
    a, b = w.grip_segment_world()
    pos, orn = p.getBasePositionAndOrientation(w.door)
    p.resetBasePositionAndOrientation(w.door, (np.asarray(pos) + goal - (a + b) / 2).tolist(), orn)


@pytest.mark.parametrize("arm", ["right_arm", "left_arm"])
def test_grasp_only_when_the_closed_hand_encloses_the_grip(arm):
    """Each hand grasps what its own grasp region encloses (the left hand was once judged by the
    right hand's tip, and grasped a handle the right hand was near)."""
    spec = DoorSpec.random(8)
    # the door well clear of the open fingers
    spec.robot = RobotPlacement(forward=0.38, lateral=0.0, yaw=0.0, shoulder="right" if arm == "right_arm" else "left")
    with open_robot("pybullet", world=spec, seed=0) as robot:
        hand, clock, gt = robot.grippers[robot.profile.hand_of(arm)], robot.clock, robot.ground_truth
        other = next(g for n, g in robot.grippers.items() if g is not hand)
        hand.close()
        clock.sleep(1.5)
        assert not hand.is_holding() and not gt.grasped()  # nothing in the hand
        hand.open()
        clock.sleep(1.5)
        _place_grip_in_hand(robot, arm)
        for _ in range(4):  # the tilted door settles on its hinge: take the residual out
            clock.sleep(0.2)
            _nudge_grip_to_region(robot, arm)
        assert not hand.is_holding()  # open hand: no grasp yet
        other.close()  # the other hand closing far from the grip holds nothing
        clock.sleep(1.5)
        assert not gt.grasped() and not other.is_holding()
        other.open()
        hand.close()
        clock.sleep(1.5)
        a, b = robot.hardware.world.grip_segment_world()
        tip = robot.hardware.T_world_base @ gt.T_base_hand(arm)
        if not hand.is_holding():
            pytest.fail(f"no grasp; grip mid in tip frame: {(inv_T(tip) @ np.append((a + b) / 2, 1))[:3]}")
        assert gt.grasped()
        assert hand.aperture() > hand.target() + 0.1  # the fingers stall on the grip
        hand.open()
        clock.sleep(0.5)
        assert not hand.is_holding() and not gt.grasped()


def test_the_joints_the_profile_freezes_stand_rigid_and_refuse_commands():
    from romeo_sdk.errors import CommandError

    with open_robot("pybullet", world=DoorSpec.random(0), seed=0) as r:
        frozen = list(r.profile.model.sim_frozen)
        assert frozen and not set(frozen) & set(r.profile.controlled_joints())
        hw = r.hardware
        with pytest.raises(CommandError, match="held rigid in this simulation"):
            hw.command_velocities([frozen[0]], np.array([0.3]))
        with pytest.raises(CommandError, match="held rigid in this simulation"):
            hw.command_positions([frozen[0]], np.array([0.3]), np.array([1.0]))
        r.right_arm.command_velocities(np.full(len(r.right_arm.joint_names), 0.2))
        r.clock.sleep(0.3)
        st = hw.read_joints(frozen)
        assert np.all(st.position == 0.0) and np.all(st.velocity == 0.0)  # nothing the arm does moves them
