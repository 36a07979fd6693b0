"""Control across a robot whose readings lag its commands (NAOqi's servos, cycles and network).

A lock-step fake robot, exact and fast: its joints integrate the commanded
velocities every 5 ms step, and report what they were ``LAG`` s before. The
loops' one-tick steps ask for the whole remaining error each tick; from a
reading that lags, each asks again for motion already commanded. Predicting
across the declared latency (``Hardware.command_latency``) is what keeps the
hand from overshooting.
"""

from __future__ import annotations

import numpy as np
import pytest

from romeo_sdk.control.motion import ArmLoop
from romeo_sdk.control.whole_body import WholeBodyController
from romeo_sdk.robot import Robot
from tests.fakes import LAG, MODEL, PROFILE, STEP, LaggingHardware, fake_robot


def _robot(lag: float, declared: float) -> Robot:
    return fake_robot(lag, declared)


def test_expected_positions_add_the_last_latency_of_commands_to_the_reading():
    robot = _robot(LAG, LAG)
    arm = robot.right_arm
    v = np.zeros(len(arm.joint_names))
    v[3] = 0.5
    for _ in range(10):  # 0.1 s at 0.5 rad/s, well past the lag
        arm.command_velocities(v)
        robot.clock.sleep(0.01)
    seen = arm.positions()
    true = robot.hardware.true_positions(arm.joint_names)
    assert true[3] - seen[3] == pytest.approx(0.5 * LAG, abs=1e-9)  # the fake lags as it says
    assert arm.expected_positions(LAG) == pytest.approx(true, abs=1e-9)
    assert np.array_equal(arm.expected_positions(0.0), seen)
    arm.stop()
    robot.clock.sleep(arm.braking_time() + LAG + STEP)  # the stop has shown: nothing is in flight any more
    assert np.array_equal(arm.expected_positions(LAG), arm.positions())


def _peak_overshoot(robot: Robot) -> tuple[str, float, float]:
    """A 6 cm hand move under ``move_to``: its outcome, the true hand's furthest excursion past the
    goal along the move (m), and where it came to rest (m from the goal)."""
    hw = robot.hardware
    loop = ArmLoop(robot, arm="right_arm")
    truth = WholeBodyController(PROFILE, MODEL, "right_arm")
    T0 = loop.sync()
    goal = T0.copy()
    d = np.array([0.0, -0.036, 0.048])  # 6 cm
    goal[:3, 3] += d
    u = d / np.linalg.norm(d)
    peak = [0.0]

    def true_hand() -> np.ndarray:
        truth.set_state(hw.true_positions(robot.right_arm.joint_names))
        return truth.T_base_tip()[:3, 3]

    def watch() -> None:
        peak[0] = max(peak[0], float((true_hand() - goal[:3, 3]) @ u))

    rep = loop.move_to(goal, timeout=3.0, guard=lambda: watch())
    robot.clock.sleep(0.2)
    watch()
    return rep.outcome, peak[0], float(np.linalg.norm(true_hand() - goal[:3, 3]))


def _cartesian_miss(robot: Robot) -> tuple[str, float]:
    """A 1 s Cartesian move of 5 cm (each tick asks for where the hand should be one tick on, with no
    speed cap: the door app's held moves): its outcome and how far the true hand ends from its goal (m)."""
    hw = robot.hardware
    loop = ArmLoop(robot, arm="right_arm")
    truth = WholeBodyController(PROFILE, MODEL, "right_arm")
    T0 = loop.sync()
    twist = np.array([0.0, -0.03, 0.04, 0.0, 0.0, 0.0])
    rep = loop.cartesian(twist, 1.0, frame="base")
    robot.clock.sleep(0.2)
    truth.set_state(hw.true_positions(robot.right_arm.joint_names))
    return rep.outcome, float(np.linalg.norm(truth.T_base_tip()[:3, 3] - (T0[:3, 3] + twist[:3])))


def test_hand_moves_across_a_declared_latency_land_without_overshoot():
    outcome, overshoot, rest = _peak_overshoot(_robot(LAG, LAG))
    assert outcome == "reached"
    assert overshoot < 0.002 and rest < 0.003
    outcome, miss = _cartesian_miss(_robot(LAG, LAG))
    assert outcome == "done" and miss < 0.002


def test_the_same_moves_with_the_latency_undeclared_overshoot():
    """What the prediction is for: read late and unpredicted, each one-tick step asks again for
    motion already on its way. A speed-capped move overshoots by about a latency of its top speed;
    an uncapped one rings and ends centimetres off."""
    _, overshoot, _ = _peak_overshoot(_robot(LAG, 0.0))
    assert overshoot > 0.002
    outcome, miss = _cartesian_miss(_robot(LAG, 0.0))
    assert outcome != "done" and miss > 0.01


def test_a_lock_step_robot_is_driven_from_its_reading_alone():
    robot = _robot(0.0, 0.0)
    loop = ArmLoop(robot, arm="right_arm")
    assert loop.latency == 0.0
    arm = robot.right_arm
    v = np.zeros(len(arm.joint_names))
    v[0] = 0.3
    arm.command_velocities(v)
    robot.clock.sleep(0.01)
    # nothing is kept where nothing lags: whatever latency a caller asks about, the reading it is
    assert np.array_equal(arm.expected_positions(0.03), arm.positions())


def test_a_recording_keeps_the_latency_its_loops_predicted_across(monkeypatch, tmp_path):
    """A re-run must predict as the run did, or its commands depart from the recorded ones."""
    from romeo_sdk import open_robot
    from romeo_sdk.hardware import Backend
    from romeo_sdk.recording.reader import Recording

    class Lagging(Backend):
        name, description, available = "lagging", "a robot whose readings lag", True

        def create(self, uri, options):
            return LaggingHardware(LAG, float(uri.query.get("latency", 0.0)))

    monkeypatch.setattr("romeo_sdk.registry.load_backend", lambda name: Lagging())
    for latency, path in ((LAG, tmp_path / "lagging.mcap"), (0.0, tmp_path / "lock_step.mcap")):
        with open_robot(f"lagging?latency={latency}", record=path) as robot:
            assert robot.hardware.command_latency == latency  # the tap passes it through
            robot.clock.sleep(0.05)
        assert Recording.load(path).command_latency == latency
