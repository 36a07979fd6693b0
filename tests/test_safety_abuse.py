"""The safety layer under random commands on PyBullet, the arm in free space (the door 1.4 m away).

Hypothesis draws sequences of velocity commands (joint subsets, speeds up to
1.5x the limits, held 1-40 ticks); through the layer, no joint may go more
than 2 mrad past a URDF limit, nor faster than 1.1x its URDF velocity limit.
``romeo bench safety`` runs the same probe on 10,000 commands for the README.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from romeo_sdk import open_robot
from romeo_sdk.profiles.profile import control_spec, load_profile
from romeo_sdk.testing.abuse import AbuseCommand, free_space, random_commands, run_abuse

N_JOINTS = 8  # ROMEO's right arm and TrunkYaw


@pytest.fixture(scope="module")
def robot():
    """ROMEO's profile as shipped: its braking plan is what is under test."""
    assert load_profile("romeo").control.acceleration > 0.0, "the profile has no braking plan"
    with open_robot("pybullet", profile="romeo", world=free_space(3), seed=7) as r:
        yield r


def _without_plan():
    base = load_profile("romeo")
    c = base.control
    table = {"tick": c.tick, "watchdog_timeout": c.watchdog_timeout, "position_margin": c.position_margin,
             "velocity_scale": c.velocity_scale, "acceleration": 0.0}
    return dataclasses.replace(base, control=control_spec(table, "the test"))


def _from_ready(robot) -> None:
    """Each example starts from the same state: the arm stopped at its ready posture."""
    arm = robot.right_arm
    arm.stop()
    ready = robot.profile.posture("ready", arm.joint_names)
    robot.ground_truth.set_joint_positions({n: ready.get(n, 0.0) for n in arm.joint_names})
    robot.clock.sleep(0.1)


@st.composite
def velocity_command(draw) -> AbuseCommand:
    joints = draw(st.lists(st.integers(0, N_JOINTS - 1), min_size=1, max_size=N_JOINTS, unique=True))
    speeds = draw(st.lists(st.floats(-1.5, 1.5), min_size=len(joints), max_size=len(joints)))
    return AbuseCommand("velocity", tuple(joints), tuple(speeds), draw(st.integers(1, 40)))


@pytest.mark.xdist_group("safety_abuse")
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
          derandomize=True)
@given(st.lists(velocity_command(), min_size=4, max_size=12))
def test_random_velocity_commands_keep_every_joint_within_its_limits(robot, commands):
    assert len(robot.right_arm.joint_names) == N_JOINTS
    _from_ready(robot)
    stats = run_abuse(robot, "right_arm", commands)
    assert stats.touching_samples == 0, "the arm touched the world: the probe is not in free space"
    assert stats.over_past_limit == 0, stats.past_limit
    assert stats.over_speed == 0, stats.speed_ratio


@pytest.mark.xdist_group("safety_abuse")
def test_stops_and_watchdog_silences_keep_every_joint_under_its_speed_limit(robot):
    commands = random_commands(np.random.default_rng(1), N_JOINTS, 1500)[1200:1300]
    _from_ready(robot)
    stats = run_abuse(robot, "right_arm", commands)
    assert stats.over_past_limit == 0, stats.past_limit
    assert stats.over_speed == 0, stats.speed_ratio


@pytest.mark.xdist_group("safety_abuse")
def test_without_the_braking_plan_the_same_probe_finds_joints_past_their_bounds():
    # the probe can fail: the stops above, on the profile with its plan turned off, fling a joint
    commands = random_commands(np.random.default_rng(1), N_JOINTS, 1500)[1200:1300]
    with open_robot("pybullet", profile=_without_plan(), world=free_space(3), seed=7) as robot:
        _from_ready(robot)
        stats = run_abuse(robot, "right_arm", commands)
    assert stats.touching_samples == 0
    assert stats.over_past_limit + stats.over_speed > 0
