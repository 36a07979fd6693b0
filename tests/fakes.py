"""A lock-step fake robot for tests of the SDK's own layers (safety, control) without a simulator.

Exact and fast: its joints integrate the commanded velocities every 5 ms step
(or servo toward commanded positions at their speeds), and report what they
were ``lag`` s before, as a robot over a network does. It records every
command the SDK sends, so a test can say what reached the robot.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware
from romeo_sdk.interfaces.clock import Clock
from romeo_sdk.interfaces.joints import JointState
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import load_profile
from romeo_sdk.robot import Robot

PROFILE = load_profile("romeo")
MODEL = KinematicModel(PROFILE)
STEP = 0.005  # s, the fake's lock-step
LAG = 0.03  # s its readings lag: what the stub's PyBullet world measured over naoqi://


class _StepClock(Clock):
    def __init__(self, hw: LaggingHardware) -> None:
        self.hw = hw

    def now(self) -> float:
        return self.hw.steps * STEP

    def sleep(self, dt: float) -> None:
        for _ in range(max(1, round(dt / STEP))):
            self.hw.step()


class LaggingHardware(Hardware):
    """Joints that move exactly at their commanded velocity and read ``lag`` s late; it declares
    ``declared`` s of latency (which a test may set wrong on purpose)."""

    clock_step = STEP

    def __init__(self, lag: float, declared: float) -> None:
        self.options = BackendOptions(profile=PROFILE, model=MODEL)
        self.command_latency = declared
        self.names = PROFILE.controlled_joints()
        ready = PROFILE.posture("ready", self.names)
        self.q = np.array([ready.get(n, 0.0) for n in self.names])
        self.v = np.zeros(len(self.names))
        self.servo: dict[int, tuple[float, float]] = {}  # joint index -> (target, speed) of a position command
        self.hands: dict[str, float] = {}
        self.velocity_commands: list[dict[str, float]] = []  # every command_velocities, as it arrived
        self.steps = 0
        self.clock = _StepClock(self)
        self.past: deque[np.ndarray] = deque([self.q.copy()] * (round(lag / STEP) + 1))

    def step(self) -> None:
        self.q = self.q + self.v * STEP
        for i, (target, speed) in self.servo.items():
            self.q[i] += float(np.clip(target - self.q[i], -speed * STEP, speed * STEP))
        self.steps += 1
        self.past.append(self.q.copy())
        self.past.popleft()

    def true_positions(self, names) -> np.ndarray:
        return np.array([self.q[self.names.index(n)] for n in names])

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def read_joints(self, names) -> JointState:
        seen = self.past[0]
        i = [self.names.index(n) for n in names]
        return JointState(tuple(names), seen[i].copy(), self.v[i].copy(), self.clock.now())

    def command_velocities(self, names, velocities) -> None:
        self.velocity_commands.append(dict(zip(names, map(float, velocities), strict=True)))
        for n, v in zip(names, velocities, strict=True):
            self.v[self.names.index(n)] = float(v)
            self.servo.pop(self.names.index(n), None)

    def command_positions(self, names, targets, speeds) -> None:
        for n, q, s in zip(names, targets, speeds, strict=True):
            self.servo[self.names.index(n)] = (float(q), float(s))

    def command_hand(self, joint, fraction, speed) -> None:
        self.hands[joint] = float(fraction)

    def read_hand(self, joint) -> float:
        return self.hands.get(joint, 1.0)

    def hand_holding(self, joint) -> bool:
        return False

    def camera_intrinsics(self, camera, resolution):
        raise NotImplementedError

    def read_rgbd(self, camera, resolution):
        raise NotImplementedError




def fake_robot(lag: float = 0.0, declared: float = 0.0) -> Robot:
    """A connected ``Robot`` on the fake: the SDK's parts and safety layer over ``LaggingHardware``."""
    hw = LaggingHardware(lag, declared)
    return Robot(hw, BackendURI("fake", "fake"), hw.options).connect()
