"""What the safety layer does with commands that are not what a command should be.

On the lock-step fake robot (tests/fakes.py), which records every command the
SDK sends: a bad command is refused with a ``CommandError`` that names the part,
the arm it was meant for is stopped (not left at its last velocity), and good
commands of every accepted form still convert to exactly the same floats.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from romeo_sdk.control.safety import real_number, to_vector
from romeo_sdk.errors import CommandError
from tests.fakes import fake_robot

HUGE = 10**400  # a Python int no float can hold


def _moving_arm():
    robot = fake_robot()
    arm = robot.right_arm
    v = np.zeros(len(arm.joint_names))
    v[3] = 0.5
    arm.command_velocities(v)
    robot.clock.sleep(0.05)
    assert robot.hardware.velocity_commands[-1][arm.joint_names[3]] == 0.5
    return robot, arm


def _bad_velocity_commands(names: tuple[str, ...]) -> list:
    n, probe = len(names), names[3]
    return [
        {probe: HUGE},
        {probe: "0.5"},
        {probe: True},
        {probe: None},
        {probe: [0.5]},
        "0.5" * n,
        True,
        None,
        0.5,
        np.zeros((2, n // 2)) if n % 2 == 0 else np.zeros((1, n)),  # the right size, the wrong shape
        np.zeros(n, dtype=bool),
        np.array(["0.1"] * n),
        [0.1] * (n - 1) + ["0.1"],
        [HUGE] + [0.0] * (n - 1),
        [True] + [0.0] * (n - 1),
        [math.nan] + [0.0] * (n - 1),
        [0.0] * (n - 1) + [-math.inf],
        [0.0] * (n + 1),
    ]


@pytest.mark.parametrize("case", range(18))
def test_a_bad_velocity_command_is_refused_and_the_arm_stopped(case):
    robot, arm = _moving_arm()
    bad = _bad_velocity_commands(arm.joint_names)
    assert len(bad) == 18
    sent = len(robot.hardware.velocity_commands)
    with pytest.raises(CommandError) as e:
        arm.command_velocities(bad[case])
    assert arm.name in str(e.value)
    # what reached the robot after the refusal: a stop of every joint (braking, under the profile's plan,
    # within its braking time), nothing else: no joint speeds up on the way
    robot.clock.sleep(arm.braking_time() + robot.clock.tick)
    after = robot.hardware.velocity_commands[sent:]
    assert after and all(v == 0.0 for v in after[-1].values())
    speeds = np.abs([[c[n] for n in arm.joint_names] for c in [robot.hardware.velocity_commands[sent - 1], *after]])
    assert np.all(np.diff(speeds, axis=0) <= 0.0), speeds
    q = arm.positions()
    robot.clock.sleep(0.3)
    assert np.array_equal(arm.positions(), q)


def test_good_commands_of_every_form_give_the_same_floats():
    names = ("a", "b", "c")
    want = np.array([0.1, -2.0, 3.0])
    forms = [[0.1, -2.0, 3], (0.1, -2, 3.0), np.array([0.1, -2.0, 3.0]), np.array([0.1, -2.0, 3.0], dtype=object),
             [np.float64(0.1), np.int64(-2), np.float32(3.0)], {"a": 0.1, "b": -2, "c": np.float64(3.0)}]
    for form in forms:
        got = to_vector(form, names, "test")
        assert got.dtype == np.float64 and np.array_equal(got, want), form
    assert np.array_equal(to_vector({"b": 1}, names, "test"), [0.0, 1.0, 0.0])
    f32 = np.array([0.1, 0.2, 0.3], dtype=np.float32)
    assert np.array_equal(to_vector(f32, names, "test"), f32.astype(float))  # as numpy converts it, bit for bit


@pytest.mark.parametrize("value", [True, np.bool_(False), "1", b"1", None, [1.0], np.zeros(1), HUGE, -HUGE,
                                   math.nan, math.inf, complex(1, 0)])
def test_only_finite_real_numbers_are_numbers(value):
    with pytest.raises(CommandError, match="x"):
        real_number(value, "x")


def test_a_huge_integer_is_named_by_its_size_not_printed():
    with pytest.raises(CommandError, match="an integer of 1329 bits does not fit a float") as e:
        real_number(HUGE, "x")
    assert len(str(e.value)) < 120


@pytest.mark.parametrize("fraction, speed", [(HUGE, 1.0), ("0.5", 1.0), (True, 1.0), (None, 1.0), (0.5, "fast"),
                                             (0.5, math.nan), (math.inf, 1.0), (0.5, 0.0), (0.5, -1.0)])
def test_a_bad_hand_command_is_refused_and_the_hand_keeps_its_aperture(fraction, speed):
    robot = fake_robot()
    hand = robot.right_hand
    hand.set_aperture(0.4)
    with pytest.raises(CommandError, match=hand.name):
        hand.set_aperture(fraction, speed)
    assert hand.target() == 0.4 and hand.aperture() == 0.4


@pytest.mark.parametrize("targets, speed", [(None, "fast"), (None, True), (None, math.nan), (None, 0.0), (None, 1.5),
                                            ({"first": HUGE}, 0.3), ({"first": "0.1"}, 0.3)])
def test_a_bad_head_command_is_refused_and_the_head_held(targets, speed):
    robot = fake_robot()
    head = robot.head
    first = head.joint_names[0]
    head.set_targets({first: 0.2}, speed=0.5)
    robot.clock.sleep(0.1)
    q = head.state().position
    cmd = {first: -0.3} if targets is None else {first: targets["first"]}
    with pytest.raises(CommandError, match=head.name):
        head.set_targets(cmd, speed=speed)
    robot.clock.sleep(0.3)
    assert head.state().position == pytest.approx(q, abs=0.05 * 0.1 + 1e-9)  # held where it was (a slow hold)


@pytest.mark.parametrize("dt", [math.nan, math.inf, None, "0.1", True, -0.1, HUGE])
def test_a_sleep_that_could_never_end_or_mean_nothing_is_refused_at_once(dt):
    robot = fake_robot()
    errors: list[BaseException] = []

    def call() -> None:
        try:
            robot.clock.sleep(dt)
        except BaseException as e:  # whatever it was, the test reports it
            errors.append(e)

    t = threading.Thread(target=call, daemon=True)
    t.start()
    t.join(timeout=5.0)
    assert not t.is_alive(), f"clock.sleep({dt!r}) did not return"
    assert len(errors) == 1 and isinstance(errors[0], CommandError), errors
    assert "clock.sleep" in str(errors[0])
    robot.clock.sleep(np.float64(0.01))  # a numpy float is a number
    robot.clock.sleep(0)
