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


# the plan under test: every joint braking at 20 rad/s^2, the light wrists at 200 (romeo bench safety measured it)
PLAN = {"acceleration": 20.0, "accelerations": {f"{s}Wrist{j}": 200.0 for s in "RL" for j in ("Roll", "Yaw", "Pitch")}}


@pytest.fixture(scope="module")
def robot():
    base = load_profile("romeo")
    c = base.control
    table = {"tick": c.tick, "watchdog_timeout": c.watchdog_timeout, "position_margin": c.position_margin,
             "velocity_scale": c.velocity_scale, **PLAN}
    control = control_spec(table, "the test")
    with open_robot("pybullet", profile=dataclasses.replace(base, control=control), world=free_space(3),
                    seed=7) as r:
        yield r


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
@pytest.mark.xfail(strict=True, reason="known gap (docs/safety.md): stop() is immediate, and a fast heavy joint "
                                       "stopped at once flings a light wrist joint past 1.1x its speed limit")
def test_stops_and_watchdog_silences_keep_every_joint_under_its_speed_limit(robot):
    commands = random_commands(np.random.default_rng(1), N_JOINTS, 1500)[1200:1300]
    _from_ready(robot)
    stats = run_abuse(robot, "right_arm", commands)
    assert stats.over_past_limit == 0, stats.past_limit
    assert stats.over_speed == 0, stats.speed_ratio
