"""Random velocity commands against the safety layer, and what the joints did: the abuse probe.

A command picks some joints of one arm, gives each a speed (as a fraction of
its velocity limit, beyond it too: the layer clamps) and holds it for a number
of control ticks; some commands are a ``stop()``, some a silence that the
watchdog must end. After every control tick the probe reads the arm's joints
and compares them with the URDF (not the margined) limits: how far past a
position limit, and how many times its velocity limit. Ticks where the robot
touches the world are counted apart, because a door pushing a joint is not
the layer's doing. ``romeo bench safety`` and ``tests/test_safety_abuse.py``
both drive it; the figures in the README come from the bench.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from romeo_sdk.robot import Robot
from romeo_sdk.world.door_spec import DoorSpec

KINDS = ("velocity", "stop", "silence")
# ticks after a contact still counted as touching: a joint the world pushed is still on its way back
AFTER_TOUCH_TICKS = 20
# ticks after an immediate stop in which a bound broken is counted as the stop's (the servos settle in about these)
AFTER_STOP_TICKS = 10


def free_space(seed: int = 3) -> DoorSpec:
    """A door world with the robot 1.4 m back from its door: nothing the arms reach but air."""
    spec = DoorSpec.random(seed)
    spec.robot = dataclasses.replace(spec.robot, forward=1.4)
    return spec.validate()


@dataclass(frozen=True)
class AbuseCommand:
    kind: str  # one of KINDS
    joints: tuple[int, ...] = ()  # indexes into the arm's joint_names
    speeds: tuple[float, ...] = ()  # fractions of each joint's velocity limit, signed
    ticks: int = 1  # control ticks the command is held (or the silence lasts)


@dataclass
class Worst:
    value: float = 0.0
    joint: str = ""
    command: int = -1

    def see(self, values: np.ndarray, names: Sequence[str], command: int) -> None:
        i = int(np.argmax(values))
        if values[i] > self.value:
            self.value, self.joint, self.command = float(values[i]), names[i], command


@dataclass
class AbuseStats:
    commands: int = 0
    samples: int = 0
    touching_samples: int = 0
    past_limit: Worst = field(default_factory=Worst)  # rad past a URDF limit, free of contact
    speed_ratio: Worst = field(default_factory=Worst)  # |v| / URDF velocity limit, free of contact
    past_limit_touching: Worst = field(default_factory=Worst)  # the same while touching the world
    over_past_limit: int = 0  # contact-free samples past a limit by more than ``past_tolerance``
    over_speed: int = 0  # contact-free samples over ``speed_tolerance`` times a velocity limit
    # of those samples (past a limit or over speed), how many came within AFTER_STOP_TICKS of an immediate stop
    # (a stop() or the watchdog ending a silence): what a braking plan cannot shape
    near_stop: int = 0

    def to_dict(self) -> dict:
        def w(x: Worst) -> dict:
            return {"value": x.value, "joint": x.joint, "command": x.command}

        return {"commands": self.commands, "samples": self.samples, "touching_samples": self.touching_samples,
                "past_limit_rad": w(self.past_limit), "speed_ratio": w(self.speed_ratio),
                "past_limit_rad_touching": w(self.past_limit_touching),
                "samples_past_limit": self.over_past_limit, "samples_over_speed": self.over_speed,
                "samples_breaking_a_bound_near_a_stop": self.near_stop}


def random_commands(rng: np.random.Generator, n_joints: int, count: int) -> list[AbuseCommand]:
    """``count`` commands: mostly velocities on 1 to all joints at up to 1.5x their limits, for 1-40 ticks."""
    out = []
    for _ in range(count):
        r = rng.random()
        if r < 0.08:
            out.append(AbuseCommand("stop"))
        elif r < 0.12:
            out.append(AbuseCommand("silence", ticks=int(rng.integers(5, 25))))
        else:
            k = int(rng.integers(1, n_joints + 1))
            joints = tuple(int(j) for j in rng.choice(n_joints, size=k, replace=False))
            speeds = tuple(float(s) for s in rng.uniform(-1.5, 1.5, size=k))
            out.append(AbuseCommand("velocity", joints, speeds, int(rng.integers(1, 41))))
    return out


def run_abuse(robot: Robot, arm_name: str, commands: Sequence[AbuseCommand],
              past_tolerance: float = 0.002, speed_tolerance: float = 1.1,
              on_command: Callable[[int], object] | None = None) -> AbuseStats:
    """Send ``commands`` to ``arm_name`` through the safety layer, one control tick at a time
    (``on_command(1)`` after each: a progress bar's ``update``)."""
    arm, clock, gt = robot.arm(arm_name), robot.clock, robot.ground_truth
    if gt is None:
        raise ValueError("the abuse probe needs a simulator's ground truth (contact)")
    names = arm.joint_names
    lo, hi, vel = robot.model.limits(names)
    tick = robot.profile.control.tick
    stats = AbuseStats()
    last_touch = -AFTER_TOUCH_TICKS - 1
    last_stop = -AFTER_STOP_TICKS - 1
    watchdog_ticks = round(robot.profile.control.watchdog_timeout / tick)
    for c_i, cmd in enumerate(commands):
        stats.commands += 1
        v = np.zeros(len(names))
        if cmd.kind == "velocity":
            v[list(cmd.joints)] = np.asarray(cmd.speeds) * vel[list(cmd.joints)]
        elif cmd.kind == "stop":
            arm.stop()
        for k in range(max(1, cmd.ticks)):
            if cmd.kind == "velocity":
                arm.command_velocities(v)
            if (cmd.kind == "stop" and k == 0) or (cmd.kind == "silence" and k == watchdog_ticks):
                last_stop = stats.samples
            clock.sleep(tick)
            if gt.touching():
                last_touch = stats.samples
            touched = stats.samples - last_touch <= AFTER_TOUCH_TICKS
            bad = _sample(stats, arm.state(), names, lo, hi, vel, touched, c_i, past_tolerance, speed_tolerance)
            stats.near_stop += int(bad and stats.samples - 1 - last_stop <= AFTER_STOP_TICKS)
        if on_command is not None:
            on_command(1)
    arm.stop()
    return stats


def _sample(stats: AbuseStats, st, names, lo, hi, vel, touching: bool, c_i: int,
            past_tolerance: float, speed_tolerance: float) -> bool:
    """Count one tick; whether it broke a bound (free of contact)."""
    past = np.maximum(st.position - hi, lo - st.position)
    ratio = np.abs(st.velocity) / vel
    stats.samples += 1
    if touching:
        stats.touching_samples += 1
        stats.past_limit_touching.see(past, names, c_i)
        return False
    stats.past_limit.see(past, names, c_i)
    stats.speed_ratio.see(ratio, names, c_i)
    over_past, over_speed = bool(np.any(past > past_tolerance)), bool(np.any(ratio > speed_tolerance))
    stats.over_past_limit += int(over_past)
    stats.over_speed += int(over_speed)
    return over_past or over_speed


__all__ = ["KINDS", "AbuseCommand", "AbuseStats", "free_space", "random_commands", "run_abuse"]
