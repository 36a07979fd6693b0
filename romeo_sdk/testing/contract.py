"""The backend contract: the tests every backend must pass, on any robot profile.

A backend (ours or a third party's) runs them by importing them into a test
module and giving them a ``robot`` fixture, an open robot on that backend::

    # tests/test_contract.py of your backend
    import pytest
    from romeo_sdk import open_robot
    from romeo_sdk.testing.contract import *  # noqa: F403 (the contract's tests)

    @pytest.fixture
    def robot():
        with open_robot("mybackend://127.0.0.1", profile="romeo") as r:
            yield r

Joints, limits and optics come from the robot's own profile, so the contract
holds for another robot as it does for ROMEO. A simulator should put a door in
front of the robot (most of the camera's pixels must have depth).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from romeo_sdk.errors import CommandError
from romeo_sdk.robot import Robot

__all__ = [
    "feed",
    "probe_arm",
    "test_bad_commands_are_rejected_and_arm_holds",
    "test_frame_ids_increase_and_stamps_follow_the_clock",
    "test_frame_shapes_dtypes_and_intrinsics",
    "test_gripper_opens_closes_and_holds_nothing_in_air",
    "test_head_reaches_clamped_targets_and_rejects_nan",
    "test_limits_never_exceeded_even_when_asked_for_more",
    "test_mapping_command_moves_only_named_joints",
    "test_stop_takes_effect_within_its_braking_time",
    "test_unknown_resolution_is_a_clear_error",
    "test_velocity_moves_joint_at_commanded_rate",
    "test_watchdog_zeroes_velocity_when_commands_stop",
]

RATE_TOL = 0.10  # relative error allowed on the commanded rate
WALL_CLOCK_TOL = 0.01  # s a wall-clock robot's instants may stray: a call's round trip, a sleep's overshoot
WALL_CLOCK_TRIES = 3  # windows a wall-clock robot's rate is measured in, at most (see the rate test)


def lock_step(robot: Robot) -> bool:
    """A simulator's or a replay's clock (``clock_step`` set): instants are exact, and so is every reading
    taken at them. On a wall-clock robot each reading lands a few milliseconds off its instant."""
    return robot.hardware.clock_step is not None


def approx_time(robot: Robot, expected: float, exact: float | None = None):
    """``expected`` exactly (to ``exact``, or pytest's default) on a lock-step clock, within
    ``WALL_CLOCK_TOL`` on a wall clock."""
    if lock_step(robot):
        return pytest.approx(expected) if exact is None else pytest.approx(expected, abs=exact)
    return pytest.approx(expected, abs=WALL_CLOCK_TOL)


def rate_span(robot: Robot) -> float:
    """How long a speed must be measured over: an instant on a lock-step clock; on a wall clock, long
    enough that ``WALL_CLOCK_TOL`` of jitter is half of ``RATE_TOL`` of it (the rest is the joint's)."""
    return 0.0 if lock_step(robot) else 2 * WALL_CLOCK_TOL / RATE_TOL


def measured_velocity(robot: Robot, arm, i: int, v=None, tick: float = 0.01) -> float:
    """Joint ``i``'s reported velocity: one reading on a lock-step clock; on a wall clock the mean of
    the readings over ``rate_span`` (still commanding ``v``, if given), as a joint's speed is a
    difference of readings whose instants jitter."""
    span = rate_span(robot)
    if span == 0.0:
        return float(arm.velocities()[i])
    readings = []
    for _ in range(round(span / tick)):
        if v is not None:
            arm.command_velocities(v)
        robot.clock.sleep(tick)
        readings.append(float(arm.velocities()[i]))
    return float(np.mean(readings))


def feed(arm, clock, v, seconds: float, tick: float = 0.01):
    """Command ``v`` every tick for ``seconds`` (as a control loop would)."""
    applied = None
    for _ in range(round(seconds / tick)):
        applied = arm.command_velocities(v)
        clock.sleep(tick)
    return applied


def probe_arm(robot: Robot):
    """The arm the contract drives (the profile's first) and its probe joint: the elbow, or what stands for it."""
    arm = next(iter(robot.arms.values()))
    joints = arm.spec.joints
    return arm, joints[3] if len(joints) > 3 else joints[-1]


# ------------------------------------------------------------------ camera
@pytest.mark.parametrize("resolution", ["vga", "qvga"])
def test_frame_shapes_dtypes_and_intrinsics(robot, resolution):
    cam = robot.camera
    spec = next(iter(robot.profile.cameras.values()))
    if resolution not in spec.resolutions:
        pytest.skip(f"the profile's camera has no {resolution}")
    cam.set_resolution(resolution)
    f = cam.read()
    k = f.intrinsics
    assert f.rgb.dtype == np.uint8 and f.rgb.shape == (k.height, k.width, 3)
    assert f.depth.dtype == np.float32 and f.depth.shape == (k.height, k.width)
    assert (k.width, k.height) == spec.resolutions[resolution]
    assert k.cx == pytest.approx((k.width - 1) / 2) and k.cy == pytest.approx((k.height - 1) / 2)
    hfov, vfov = k.fov_deg
    assert hfov == pytest.approx(spec.hfov_deg, abs=1) and vfov == pytest.approx(spec.vfov_deg, abs=1)
    valid = f.depth[np.isfinite(f.depth)]
    assert valid.size > 0.5 * f.depth.size
    assert valid.min() >= k.min_range and valid.max() <= k.max_range
    assert f.T_base_camera.shape == (4, 4)
    np.testing.assert_allclose(f.T_base_camera[:3, :3] @ f.T_base_camera[:3, :3].T, np.eye(3), atol=1e-6)
    if lock_step(robot):
        assert f.stamp == pytest.approx(robot.clock.now())
    else:  # a frame takes its transfer's time: stamped within the read, give or take WALL_CLOCK_TOL
        t0 = robot.clock.now()
        g = cam.read()
        assert t0 - WALL_CLOCK_TOL <= g.stamp <= robot.clock.now() + WALL_CLOCK_TOL


def test_frame_ids_increase_and_stamps_follow_the_clock(robot):
    clock = robot.clock
    t0 = clock.now()
    a = robot.camera.read()
    t1 = clock.now()
    clock.sleep(0.1)
    t2 = clock.now()
    b = robot.camera.read()
    t3 = clock.now()
    assert b.frame_id > a.frame_id
    if lock_step(robot):
        assert b.stamp - a.stamp == pytest.approx(0.1, abs=1e-9)
    else:  # each frame stamped within its read (which takes its transfer's time), 0.1 s of sleep apart
        tol = WALL_CLOCK_TOL
        assert t0 - tol <= a.stamp <= t1 + tol and t2 - tol <= b.stamp <= t3 + tol
        assert t2 - t1 == pytest.approx(0.1, abs=tol)
        assert 0.1 - tol <= b.stamp - a.stamp <= 0.1 + (t1 - t0) + (t3 - t2) + tol


def test_unknown_resolution_is_a_clear_error(robot):
    with pytest.raises(CommandError, match="vga"):
        robot.camera.set_resolution("8k")


# -------------------------------------------------------------------- arm
def _rate_window(robot: Robot, arm, i: int, cmd) -> tuple[float, float]:
    """Joint ``i``'s rate over 0.3 s of commands at ``cmd`` (after 0.1 s to reach speed), and its
    reported velocity just after."""
    clock = robot.clock
    feed(arm, clock, cmd, 0.1)  # let the motor reach speed
    q1, t1 = arm.positions()[i], clock.now()
    feed(arm, clock, cmd, 0.3)
    q2, t2 = arm.positions()[i], clock.now()
    return (q2 - q1) / (t2 - t1), measured_velocity(robot, arm, i, cmd)


def test_velocity_moves_joint_at_commanded_rate(robot):
    """The probe joint, the first joint and the first whole-body joint, each at its own speed.

    A lock-step robot gets one window. A wall-clock robot gets up to ``WALL_CLOCK_TRIES``: a client
    the OS left waiting past a velocity backend's lead (as on a machine running other tests) finds
    its joint waiting, which is that backend's safety and not a wrong rate; a wrong rate fails them
    all."""
    arm, probe = probe_arm(robot)
    clock = robot.clock
    cases = [(probe, 0.4), (arm.spec.joints[0], -0.3)] + [(j, 0.2) for j in arm.spec.whole_body_joints[:1]]
    tries = 1 if lock_step(robot) else WALL_CLOCK_TRIES
    for joint, v in cases:
        i = arm.joint_names.index(joint)
        cmd = np.zeros(len(arm.joint_names))
        cmd[i] = v
        seen = []
        for _ in range(tries):
            q0 = arm.positions()[i]
            rate, reported = _rate_window(robot, arm, i, cmd)
            assert np.sign(arm.positions()[i] - q0) == np.sign(v), joint
            seen.append((rate, reported))
            if rate == pytest.approx(v, rel=RATE_TOL) and reported == pytest.approx(v, rel=0.2):
                break
            v, cmd = -v, -cmd  # back the way it came, so the next window stays clear of the limits
        else:
            pytest.fail(f"{joint}: commanded {abs(v)} rad/s, measured (rate, reported) {seen}")
        arm.stop()
        clock.sleep(0.1)


def test_limits_never_exceeded_even_when_asked_for_more(robot):
    arm, probe = probe_arm(robot)
    clock, lim = robot.clock, arm.limits
    i = arm.joint_names.index(probe)
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 50.0  # far past the velocity limit, toward the upper position limit
    peak_v, peak_q = 0.0, -np.inf
    span = rate_span(robot)  # on a wall clock, the speed over this span of readings (see rate_span)
    seen: list[tuple[float, float]] = []
    for _ in range(300):
        applied = arm.command_velocities(cmd)
        assert np.all(np.abs(applied) <= lim.velocity + 1e-12)
        clock.sleep(0.01)
        peak_q = max(peak_q, arm.positions()[i])
        if span == 0.0:
            peak_v = max(peak_v, abs(arm.velocities()[i]))
            continue
        seen.append((clock.now(), arm.positions()[i]))
        old = [(t, q) for t, q in seen if seen[-1][0] - t >= span]
        if old:
            peak_v = max(peak_v, abs(seen[-1][1] - old[-1][1]) / (seen[-1][0] - old[-1][0]))
    urdf_upper = robot.model.joints[probe].upper
    assert peak_q <= lim.upper[i] + 0.005 < urdf_upper
    assert peak_v <= lim.velocity[i] * 1.1
    assert arm.positions()[i] == pytest.approx(lim.upper[i], abs=0.01)  # it did get there


def test_stop_takes_effect_within_its_braking_time(robot):
    """A stop lands within one tick, or, where the profile gives a braking plan, within the time the
    joint's acceleration needs from its speed; it never speeds up on the way, and then the joint holds."""
    arm, probe = probe_arm(robot)
    clock, tick = robot.clock, robot.profile.control.tick
    i = arm.joint_names.index(probe)
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 0.5
    feed(arm, clock, cmd, 0.3)
    assert abs(measured_velocity(robot, arm, i, cmd)) > 0.4
    acc = arm.limits.acceleration
    braking = 0.5 / acc[i] if acc is not None and acc[i] > 0.0 else 0.0
    q0 = arm.positions()[i]
    arm.stop()
    arm.stop()  # idempotent
    if lock_step(robot):
        for _ in range(math.ceil(braking / tick - 1e-9)):
            clock.sleep(tick)
            assert abs(arm.velocities()[i]) < 0.5 + 0.05
        clock.sleep(tick)
        assert abs(arm.velocities()[i]) < 0.05
    else:  # the stop travels to the robot: braking, a tick and WALL_CLOCK_TOL, then the joint holds (below)
        clock.sleep(braking + tick + WALL_CLOCK_TOL)
    q = arm.positions()[i]
    # no further than the ramp (v^2 / 2a) and a tick at speed, and on a wall clock what its latency carries
    slack = 0.0 if lock_step(robot) else 0.5 * (WALL_CLOCK_TOL + robot.hardware.command_latency)
    assert abs(q - q0) <= 0.5 * braking / 2.0 + 0.5 * tick + slack + 0.002
    clock.sleep(0.3)
    assert arm.positions()[i] == pytest.approx(q, abs=0.005)
    assert abs(arm.velocities()[i]) < 0.05


def test_watchdog_zeroes_velocity_when_commands_stop(robot):
    arm, probe = probe_arm(robot)
    clock = robot.clock
    i = arm.joint_names.index(probe)
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 0.5
    arm.command_velocities(cmd)
    q0 = arm.positions()[i]
    clock.sleep(1.0)  # no further command: the watchdog must fire after its timeout
    moved = arm.positions()[i] - q0
    timeout = robot.profile.control.watchdog_timeout
    assert 0.5 * timeout * 0.5 < moved < 0.5 * (timeout + 0.05)
    assert abs(arm.velocities()[i]) < 0.02


def _bad_commands(arm, probe: str) -> list:
    n = len(arm.joint_names)
    return [[math.nan] + [0.0] * (n - 1), [0.0, math.inf] + [0.0] * (n - 2), [0.1, 0.1] if n != 2 else [0.1],
            {probe: 0.1, "NoSuchJoint": 0.2}, "fast"]


@pytest.mark.parametrize("case", range(5))
def test_bad_commands_are_rejected_and_arm_holds(robot, case):
    arm, probe = probe_arm(robot)
    clock = robot.clock
    bad = _bad_commands(arm, probe)[case]
    i = arm.joint_names.index(probe)
    cmd = np.zeros(len(arm.joint_names))
    cmd[i] = 0.5
    feed(arm, clock, cmd, 0.2)
    with pytest.raises(CommandError) as e:
        arm.command_velocities(bad)
    assert arm.name in str(e.value)
    acc = arm.limits.acceleration
    clock.sleep(0.02 + (0.5 / acc[i] if acc is not None and acc[i] > 0.0 else 0.0))  # the stop, braked
    q = arm.positions()[i]
    clock.sleep(0.3)
    assert arm.positions()[i] == pytest.approx(q, abs=0.005)


def test_mapping_command_moves_only_named_joints(robot):
    arm, probe = probe_arm(robot)
    clock = robot.clock
    q0 = arm.positions()
    feed(arm, clock, {probe: 0.3}, 0.3)
    dq = arm.positions() - q0
    i = arm.joint_names.index(probe)
    assert dq[i] > 0.05
    assert np.all(np.abs(np.delete(dq, i)) < 0.01)


# ------------------------------------------------------------------- head
def test_head_reaches_clamped_targets_and_rejects_nan(robot):
    if not robot.heads:
        pytest.skip("the profile has no head")
    head, clock = robot.head, robot.clock
    first, second = head.joint_names[:2]
    applied = head.set_targets({first: -0.3, second: 5.0}, speed=0.8)
    assert applied[1] == pytest.approx(head.limits.upper[1])
    clock.sleep(2.0)
    q = head.state().position
    assert q[0] == pytest.approx(-0.3, abs=0.02)
    assert q[1] == pytest.approx(head.limits.upper[1], abs=0.02)
    with pytest.raises(CommandError):
        head.set_targets([math.nan] + [0.0] * (len(head.joint_names) - 1))
    with pytest.raises(CommandError):
        head.set_targets({"NoSuchJoint": 0.1})


# ---------------------------------------------------------------- gripper
def test_gripper_opens_closes_and_holds_nothing_in_air(robot):
    arm, _ = probe_arm(robot)
    hand, clock = robot.gripper(robot.profile.hand_of(arm.name)), robot.clock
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
