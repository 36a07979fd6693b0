"""The safety layer's braking plan, as pure functions: a joint is slowed early enough to stop at its limit.

An ideal joint here brakes at exactly the profile's acceleration and applies
each command one tick (plus the robot's latency) after it was computed; from
any speed the layer allows, it must never cross its margined limit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from romeo_sdk.control.safety import braking_speed, limit_velocity
from romeo_sdk.errors import ProfileError
from romeo_sdk.interfaces.joints import JointLimits
from romeo_sdk.profiles.profile import control_spec

DT = 0.01


def _limits(n: int, accel: float | None) -> JointLimits:
    return JointLimits(tuple(f"j{i}" for i in range(n)), np.full(n, -1.0), np.full(n, 1.0), np.full(n, 3.0),
                       None if accel is None else np.full(n, accel))


def test_braking_speed_stops_exactly_within_the_room():
    rng = np.random.default_rng(0)
    room, a, t = rng.uniform(0, 0.5, 200), rng.uniform(1, 300, 200), rng.uniform(0, 0.08, 200)
    for r, acc, tt in zip(room, a, t, strict=True):
        v = braking_speed(np.array([r]), np.array([acc]), tt)[0]
        assert v * tt + v * v / (2 * acc) == pytest.approx(r, rel=1e-9, abs=1e-12)
    assert braking_speed(np.array([0.0]), np.array([20.0]), DT)[0] == 0.0
    assert braking_speed(np.array([0.1]), np.array([0.0]), DT)[0] == np.inf  # no known acceleration: no bound


def test_without_accelerations_the_limits_are_the_ones_before_the_plan():
    """Bit for bit what the layer computed before it had a braking plan (a profile without one)."""
    rng = np.random.default_rng(1)
    lim = _limits(8, None)
    for _ in range(200):
        v, q = rng.uniform(-5, 5, 8), rng.uniform(-1.2, 1.2, 8)
        old = np.minimum(np.maximum(np.maximum(np.minimum(v, lim.velocity), -lim.velocity),
                                    np.minimum((lim.lower - q) / (3 * DT), 0.0)),
                         np.maximum((lim.upper - q) / (3 * DT), 0.0))
        assert np.array_equal(limit_velocity(v, q, lim, DT, held=rng.uniform(-3, 3, 8)), old)


@pytest.mark.parametrize("accel, latency", [(20.0, 0.0), (20.0, 0.03), (200.0, 0.0), (5.0, 0.03)])
def test_a_joint_driven_at_its_limit_stops_before_it(accel, latency):
    """Full speed requested toward the upper limit, then away, then toward again: the joint, braking at
    ``accel`` and applying each command ``latency`` late, never passes the limit, and each command
    changes the last by at most accel * dt."""
    lim = _limits(1, accel)
    lag = round(latency / DT)
    q, v_joint, held = np.array([-0.9]), 0.0, np.zeros(1)
    queue = [0.0] * lag
    worst = -np.inf
    for k in range(600):
        want = np.array([3.0 if (k // 200) % 2 == 0 else -3.0])
        in_flight = DT * sum(queue)  # as SafeArm.expected_positions predicts it
        v = limit_velocity(want, q + in_flight, lim, DT, held)
        assert abs(v[0] - held[0]) <= accel * DT + 1e-12
        held = v
        queue.append(float(v[0]))
        target = queue.pop(0)
        # the ideal servo: reaches the commanded speed at its braking acceleration
        v_joint += float(np.clip(target - v_joint, -accel * DT, accel * DT))
        q = q + v_joint * DT
        worst = max(worst, float(q[0]))
    assert worst <= 1.0 + 1e-9, worst
    assert worst > 0.95  # it did go most of the way: the plan is not a wall far short of the limit


def test_a_profile_acceleration_must_be_a_number_zero_or_above():
    base = {"tick": 0.01, "watchdog_timeout": 0.1, "position_margin": 0.02, "velocity_scale": 0.9}
    spec = control_spec({**base, "acceleration": 20.0, "accelerations": {"RWristYaw": 200.0}}, "t.toml")
    assert spec.acceleration_of("RWristYaw") == 200.0 and spec.acceleration_of("RElbowYaw") == 20.0
    assert dataclasses.replace(spec, acceleration=0.0).acceleration_of("X") == 0.0
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ProfileError, match=r"control\.acceleration"):
            control_spec({**base, "acceleration": bad}, "t.toml")
    with pytest.raises(ProfileError, match=r"control\.accelerations\.RWristYaw"):
        control_spec({**base, "accelerations": {"RWristYaw": -5.0}}, "t.toml")


@pytest.mark.parametrize("every_tick", [True, False])
def test_a_command_beyond_the_plan_ramps_one_step_of_acceleration_a_tick(every_tick):
    # on the lock-step fake robot: commanded every tick, or once and left to the ticks inside the sleep,
    # the velocity the robot holds grows by acceleration * tick per tick, never by two such steps
    from tests.fakes import fake_robot

    robot = fake_robot()
    arm, tick = robot.right_arm, robot.clock.tick
    a = arm.limits.acceleration
    assert a is not None
    v = np.zeros(len(arm.joint_names))
    v[:4] = arm.limits.velocity[:4] * np.array([1.0, -1.0, 1.0, -1.0])  # far beyond one step
    held = []
    for k in range(8):
        if every_tick or k == 0:
            arm.command_velocities(v)
        last = robot.hardware.velocity_commands[-1]  # what the robot holds from this instant on
        held.append(np.array([last[n] for n in arm.joint_names]))
        robot.clock.sleep(tick)
    steps = np.abs(np.diff([np.zeros(len(v)), *held], axis=0))
    assert np.all(steps <= a * tick + 1e-12), steps / tick
    assert np.all(steps[:, 0] == pytest.approx(a[0] * tick))  # and it does take each tick's step


def test_a_joint_space_move_ramps_along_its_line_within_the_plan():
    from romeo_sdk.control.posture import within_plan

    held = np.array([0.1, -0.2, 0.0, 0.5])
    want = np.array([2.0, 1.0, -0.6, 0.5])
    step = np.array([0.2, 0.2, 2.0, 0.0])  # the last joint has no bound
    v = within_plan(want, held, step)
    assert np.all(np.abs(v - held)[:3] <= step[:3] + 1e-12)
    d, dv = want - held, v - held
    assert np.allclose(dv, d * (dv[0] / d[0]))  # every joint by the same share: the line is kept
    assert np.array_equal(within_plan(held + 0.1 * step, held, step), held + 0.1 * step)  # within: as asked
