"""The contract every backend must pass (parametrized over CONTRACT_BACKENDS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.errors import CommandError
from romeo_sdk.world.door_spec import DoorSpec
from tests.conftest import feed

RATE_TOL = 0.10  # relative error allowed on the commanded rate


# ------------------------------------------------------------------ camera
@pytest.mark.parametrize("resolution", ["vga", "qvga"])
def test_frame_shapes_dtypes_and_intrinsics(robot, resolution):
    cam = robot.camera
    cam.set_resolution(resolution)
    f = cam.read()
    k = f.intrinsics
    assert f.rgb.dtype == np.uint8 and f.rgb.shape == (k.height, k.width, 3)
    assert f.depth.dtype == np.float32 and f.depth.shape == (k.height, k.width)
    assert (k.width, k.height) == robot.profile.cameras["camera"].resolutions[resolution]
    assert k.cx == pytest.approx((k.width - 1) / 2) and k.cy == pytest.approx((k.height - 1) / 2)
    hfov, vfov = k.fov_deg
    assert hfov == pytest.approx(72, abs=1) and vfov == pytest.approx(55, abs=1)
    valid = f.depth[np.isfinite(f.depth)]
    assert valid.size > 0.5 * f.depth.size
    assert valid.min() >= k.min_range and valid.max() <= k.max_range
    assert f.T_base_camera.shape == (4, 4)
    np.testing.assert_allclose(f.T_base_camera[:3, :3] @ f.T_base_camera[:3, :3].T, np.eye(3), atol=1e-6)
    assert f.stamp == pytest.approx(robot.clock.now())


def test_frame_ids_increase_and_stamps_follow_the_clock(robot):
    a = robot.camera.read()
    robot.clock.sleep(0.1)
    b = robot.camera.read()
    assert b.frame_id > a.frame_id
    assert b.stamp - a.stamp == pytest.approx(0.1, abs=1e-9)


def test_unknown_resolution_is_a_clear_error(robot):
    with pytest.raises(CommandError, match="vga"):
        robot.camera.set_resolution("8k")


# -------------------------------------------------------------------- arm
@pytest.mark.parametrize("joint,v", [("RElbowYaw", 0.4), ("RShoulderPitch", -0.3), ("TrunkYaw", 0.2)])
def test_velocity_moves_joint_at_commanded_rate(robot, joint, v):
    arm, clock = robot.right_arm, robot.clock
    i = arm.joint_names.index(joint)
    q0 = arm.positions()[i]
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = v
    feed(arm, clock, cmd, 0.1)  # let the motor reach speed
    q1, t1 = arm.positions()[i], clock.now()
    feed(arm, clock, cmd, 0.3)
    q2, t2 = arm.positions()[i], clock.now()
    assert np.sign(q2 - q0) == np.sign(v)
    rate = (q2 - q1) / (t2 - t1)
    assert rate == pytest.approx(v, rel=RATE_TOL)
    assert arm.velocities()[i] == pytest.approx(v, rel=0.2)


def test_limits_never_exceeded_even_when_asked_for_more(robot):
    arm, clock = robot.right_arm, robot.clock
    lim = arm.limits
    i = arm.joint_names.index("RElbowYaw")
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 50.0  # far past the velocity limit, toward the upper position limit
    peak_v, peak_q = 0.0, -np.inf
    for _ in range(300):
        applied = arm.command_velocities(cmd)
        assert np.all(np.abs(applied) <= lim.velocity + 1e-12)
        clock.sleep(0.01)
        peak_q = max(peak_q, arm.positions()[i])
        peak_v = max(peak_v, abs(arm.velocities()[i]))
    urdf_upper = robot.model.joints["RElbowYaw"].upper
    assert peak_q <= lim.upper[i] + 0.005 < urdf_upper
    assert peak_v <= lim.velocity[i] * 1.1
    assert arm.positions()[i] == pytest.approx(lim.upper[i], abs=0.01)  # it did get there


def test_stop_takes_effect_within_one_tick(robot):
    arm, clock = robot.right_arm, robot.clock
    i = arm.joint_names.index("RElbowYaw")
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 0.5
    feed(arm, clock, cmd, 0.3)
    assert abs(arm.velocities()[i]) > 0.4
    arm.stop()
    arm.stop()  # idempotent
    clock.sleep(robot.profile.control.tick)
    assert abs(arm.velocities()[i]) < 0.05
    q = arm.positions()[i]
    clock.sleep(0.3)
    assert arm.positions()[i] == pytest.approx(q, abs=0.005)


def test_watchdog_zeroes_velocity_when_commands_stop(robot):
    arm, clock = robot.right_arm, robot.clock
    i = arm.joint_names.index("RElbowYaw")
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 0.5
    arm.command_velocities(cmd)
    q0 = arm.positions()[i]
    clock.sleep(1.0)  # no further command: the watchdog must fire after 0.1 s
    moved = arm.positions()[i] - q0
    timeout = robot.profile.control.watchdog_timeout
    assert 0.5 * timeout * 0.5 < moved < 0.5 * (timeout + 0.05)
    assert abs(arm.velocities()[i]) < 0.02


@pytest.mark.parametrize("bad", [
    [math.nan, 0, 0, 0, 0, 0, 0, 0],
    [0, math.inf, 0, 0, 0, 0, 0, 0],
    [0.1, 0.1],
    {"RElbowYaw": 0.1, "LeftFoot": 0.2},
    "fast",
])
def test_bad_commands_are_rejected_and_arm_holds(robot, bad):
    arm, clock = robot.right_arm, robot.clock
    i = arm.joint_names.index("RElbowYaw")
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 0.5
    feed(arm, clock, cmd, 0.2)
    with pytest.raises(CommandError) as e:
        arm.command_velocities(bad)
    assert "right_arm" in str(e.value)
    clock.sleep(0.02)
    q = arm.positions()[i]
    clock.sleep(0.3)
    assert arm.positions()[i] == pytest.approx(q, abs=0.005)


def test_mapping_command_moves_only_named_joints(robot):
    arm, clock = robot.right_arm, robot.clock
    q0 = arm.positions()
    feed(arm, clock, {"RElbowYaw": 0.3}, 0.3)
    dq = arm.positions() - q0
    i = arm.joint_names.index("RElbowYaw")
    assert dq[i] > 0.05
    assert np.all(np.abs(np.delete(dq, i)) < 0.01)


# ------------------------------------------------------------------- head
def test_head_reaches_clamped_targets_and_rejects_nan(robot):
    head, clock = robot.head, robot.clock
    applied = head.set_targets({"NeckYaw": -0.3, "NeckPitch": 5.0}, speed=0.8)
    assert applied[1] == pytest.approx(head.limits.upper[1])
    clock.sleep(2.0)
    q = head.state().position
    assert q[0] == pytest.approx(-0.3, abs=0.02)
    assert q[1] == pytest.approx(head.limits.upper[1], abs=0.02)
    with pytest.raises(CommandError):
        head.set_targets([math.nan, 0, 0, 0])
    with pytest.raises(CommandError):
        head.set_targets({"Eyebrow": 0.1})


# ---------------------------------------------------------------- gripper
def test_gripper_opens_closes_and_holds_nothing_in_air(robot):
    hand, clock = robot.right_hand, robot.clock
    hand.close()
    clock.sleep(1.5)
    assert hand.aperture() == pytest.approx(0.0, abs=0.05)
    assert not hand.is_holding()
    hand.open()
    clock.sleep(1.5)
    assert hand.aperture() == pytest.approx(1.0, abs=0.05)
    hand.set_aperture(0.4)
    clock.sleep(1.5)
    assert hand.aperture() == pytest.approx(0.4, abs=0.05)
    with pytest.raises(CommandError):
        hand.set_aperture(math.nan)
    assert hand.target() == pytest.approx(0.4)


# ------------------------------------------------------------ determinism
def _run(uri: str, seed: int):
    with open_robot(uri, world=DoorSpec.random(5), seed=seed) as r:
        r.camera.set_resolution("qvga")
        arm = r.right_arm
        traj, frames = [], []
        for i in range(60):
            v = np.zeros(len(arm.joint_names))
            v[0] = 0.4 * math.sin(i / 10)
            v[3] = 0.3
            arm.command_velocities(v)
            r.clock.sleep(0.01)
            traj.append(arm.positions().copy())
            if i % 20 == 0:
                frames.append(r.camera.read().depth.copy())
        return np.array(traj), frames


def test_same_seed_same_run_bit_for_bit(backend_uri):
    if backend_uri == "replay":
        pytest.skip("a replay has no seed to vary: it returns its recording (test_replay re-runs one bit for bit)")
    t1, f1 = _run(backend_uri, 11)
    t2, f2 = _run(backend_uri, 11)
    assert np.array_equal(t1, t2)
    for a, b in zip(f1, f2, strict=True):
        assert np.array_equal(a, b, equal_nan=True)
    _, f3 = _run(backend_uri, 12)
    assert not np.array_equal(f1[0], f3[0], equal_nan=True)  # the seed drives the noise
