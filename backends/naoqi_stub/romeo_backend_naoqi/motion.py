"""NAOqi's motion semantics over a ``World``: targets, speed fractions, timed interpolations, stiffness.

What a robot's motion layer does between ALMotion and its motors, one fixed
cycle at a time: every stiff joint's actuator value moves toward its target at
the commanded speed (or along its timed interpolation), never past the joint's
limits nor faster than its velocity limit; a joint with stiffness 0 neither
holds nor servos (its actuator follows its sensor). The server's cycle thread
calls ``step``; ALMotion's calls change targets under the command lock, and
the blocking ones wait on it.
"""

from __future__ import annotations

import math
import threading
from bisect import bisect_right
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass

from romeo_sdk.errors import CommandError
from romeo_sdk.profiles.profile import NaoqiSpec

from .world import World

BLOCKING_SLACK = 5.0  # s a blocking call may wait past its planned end before it gives up


@dataclass
class _Track:
    """A timed interpolation of one joint: keyframes at world times, linear in between."""

    times: list[float]
    values: list[float]

    def value(self, t: float) -> float:
        i = bisect_right(self.times, t)
        if i == 0:
            return self.values[0]
        if i >= len(self.times):
            return self.values[-1]
        t0, t1 = self.times[i - 1], self.times[i]
        a = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        return self.values[i - 1] + a * (self.values[i] - self.values[i - 1])

    @property
    def end(self) -> float:
        return self.times[-1]


def _number(v: object, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CommandError(f"{what} must be a number, got {type(v).__name__} {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise CommandError(f"{what} must be finite, got {f}")
    return f


def _fraction(v: object) -> float:
    f = _number(v, "fractionMaxSpeed")
    if not 0.0 < f <= 1.0:
        raise CommandError(f"fractionMaxSpeed must be in (0, 1], got {f}")
    return f


class MotionLayer:
    def __init__(self, world: World, naoqi: NaoqiSpec) -> None:
        self.world = world
        self.naoqi = naoqi
        self.joints = world.joints  # complete once the world has started (a world process says them then)
        self.chains: dict[str, tuple[str, ...]] = {}
        self.cycle = naoqi.cycle
        self.lock = threading.Condition()  # the commands: targets, speeds, tracks, stiffness, actuators
        self.world_lock = threading.Lock()  # the world's calls (a cycle's physics, a render)
        self.time = 0.0
        self.sensors: dict[str, float] = {}
        self.actuators: dict[str, float] = {}
        self.targets: dict[str, float] = {}
        self.speeds: dict[str, float] = {}
        self.stiffness: dict[str, float] = {}
        self.tracks: dict[str, _Track] = {}
        self.epoch = 0  # bumped by every stop: blocking calls started before it return
        self.on_cycle: list[Callable[[], None]] = []

    def start(self) -> None:
        with self.lock, self.world_lock:
            self.world.start()
            self.joints = self.world.joints
            self.chains = {c: tuple(j for j in names if j in self.joints) for c, names in self.naoqi.chains.items()}
            self.speeds = {n: 0.0 for n in self.joints}
            self.stiffness = {n: 1.0 for n in self.joints}
            self.sensors = self.world.read_sensors()
            self.actuators = dict(self.sensors)
            self.targets = dict(self.sensors)

    # ----------------------------------------------------------- names
    def resolve(self, names: object) -> list[str]:
        """Joint names from a joint, a chain ("RArm", "Head"), "Body", or a list of any of those."""
        items = [names] if isinstance(names, str) else names
        if not isinstance(items, (list, tuple)) or not items:
            raise CommandError(f"names must be a joint or chain name or a list of them, got {names!r}")
        out: list[str] = []
        for n in items:
            if not isinstance(n, str):
                raise CommandError(f"a joint name must be a string, got {type(n).__name__} {n!r}")
            if n == "Body":
                out += list(self.joints)
            elif n in self.chains:
                out += list(self.chains[n])
            elif n in self.joints:
                out.append(n)
            else:
                raise CommandError(f"unknown joint or chain '{n}'; chains: Body, {', '.join(self.chains)}")
        return out

    @staticmethod
    def _per_joint(values: object, count: int, what: str) -> list[object]:
        """One value per joint: a list of ``count``, or a single value for a single joint or for all."""
        if isinstance(values, (list, tuple)):
            if len(values) != count:
                raise CommandError(f"{what}: {len(values)} values for {count} joints")
            return list(values)
        return [values] * count

    # -------------------------------------------------------- commands
    def set_angles(self, names: object, angles: object, fraction: object, relative: bool = False) -> None:
        joints = self.resolve(names)
        values = [_number(a, "an angle") for a in self._per_joint(angles, len(joints), "angles")]
        f = _fraction(fraction)
        with self.lock:
            for n, a in zip(joints, values, strict=True):
                j = self.joints[n]
                self.tracks.pop(n, None)
                self.targets[n] = j.clip(self.actuators[n] + a if relative else a)
                self.speeds[n] = f * j.velocity

    def interpolate(self, names: object, angle_lists: object, time_lists: object, absolute: object) -> float:
        """Start timed interpolations; returns the world time they end at (see ``wait_until``)."""
        joints = self.resolve(names)
        def flat(x: object) -> bool:
            return not isinstance(x, (list, tuple)) or all(not isinstance(e, (list, tuple)) for e in x)

        if len(joints) == 1 and flat(angle_lists):  # one joint: its keyframes, or one angle
            angles, times = [angle_lists], [time_lists]
        else:
            angles = self._per_joint(angle_lists, len(joints), "angleLists")
            nested = any(isinstance(a, (list, tuple)) for a in angles)
            # one time list shared by every joint's keyframes, or one list per joint
            times = ([time_lists] * len(joints) if nested and flat(time_lists)
                     else self._per_joint(time_lists, len(joints), "timeLists"))
        if not isinstance(absolute, bool):
            raise CommandError(f"isAbsolute must be a bool, got {absolute!r}")
        with self.lock:
            now, end = self.time, self.time
            tracks = {}
            for n, a, t in zip(joints, angles, times, strict=True):
                a = a if isinstance(a, (list, tuple)) else [a]
                t = t if isinstance(t, (list, tuple)) else [t]
                if len(a) != len(t) or not a:
                    raise CommandError(f"{n}: {len(a)} angles for {len(t)} times")
                ts = [_number(x, "a time") for x in t]
                if ts[0] <= 0 or any(b <= c for b, c in zip(ts[1:], ts, strict=False)):
                    raise CommandError(f"{n}: times must be positive and increasing, got {ts}")
                j, base = self.joints[n], self.actuators[n]
                vs = [j.clip((0.0 if absolute else base) + _number(x, "an angle")) for x in a]
                tracks[n] = _Track([now] + [now + x for x in ts], [base, *vs])
                end = max(end, now + ts[-1])
            for n, tr in tracks.items():
                self.tracks[n] = tr
                self.targets[n] = tr.values[-1]
            return end

    def set_stiffness(self, names: object, values: object) -> None:
        joints = self.resolve(names)
        vals = [_number(v, "a stiffness") for v in self._per_joint(values, len(joints), "stiffnesses")]
        with self.lock:
            for n, v in zip(joints, vals, strict=True):
                self.stiffness[n] = min(1.0, max(0.0, v))
                if self.stiffness[n] == 0.0:
                    self.tracks.pop(n, None)

    def stop(self, joints: Sequence[str] | None = None) -> None:
        """Every (or these) joint's motion ends where its actuator is now; blocking calls return."""
        with self.lock:
            for n in joints or list(self.joints):
                self.tracks.pop(n, None)
                self.targets[n] = self.actuators[n]
            self.epoch += 1
            self.lock.notify_all()

    def wait_until(self, done: Callable[[], bool], deadline: float) -> bool:
        """Block until ``done()`` (checked each cycle), a stop, or world time ``deadline`` plus slack."""
        with self.lock:
            epoch = self.epoch
            while not done():
                if self.epoch != epoch or self.time > deadline + BLOCKING_SLACK:
                    return False
                self.lock.wait(timeout=0.5)
            return True

    def world_access(self) -> AbstractContextManager[object]:
        """The world's lock, where the world needs one (a world process serialises its own calls)."""
        return nullcontext() if self.world.thread_safe else self.world_lock

    # ----------------------------------------------------------- cycle
    def step(self, dt: float) -> None:
        """One motion cycle of ``dt`` seconds: setpoints under the command lock, the world under its own,
        so a client's call waits for neither the physics nor a render."""
        with self.lock:
            t1 = self.time + dt
            out: dict[str, float] = {}
            for n, j in self.joints.items():
                if self.stiffness[n] <= 0.0:
                    self.actuators[n] = self.targets[n] = self.sensors[n]
                    self.tracks.pop(n, None)  # a limp joint does not run an interpolation, nor resume it later
                    continue
                track = self.tracks.get(n)
                if track is not None:
                    goal, top = track.value(t1), j.velocity
                else:
                    goal, top = self.targets[n], self.speeds[n]
                a = self.actuators[n]
                d = max(-top * dt, min(top * dt, goal - a))
                self.actuators[n] = out[n] = j.clip(a + d)
                # an interpolation faster than the joint's velocity limit ends late, at its last keyframe
                if track is not None and t1 >= track.end and abs(goal - self.actuators[n]) <= 1e-9:
                    del self.tracks[n]
        with self.world_access():
            sensors = self.world.cycle(out, dt)
        with self.lock:
            self.sensors = sensors  # replaced whole, never changed in place: readers need no lock
            self.time = t1
            for hook in self.on_cycle:
                hook()
            self.lock.notify_all()

    def settled(self, joints: Sequence[str], tol: float = 1e-6) -> bool:
        """Whether these joints' actuators have reached their targets and no interpolation runs."""
        return all((n not in self.tracks and abs(self.actuators[n] - self.targets[n]) <= tol)
                   or self.stiffness[n] <= 0.0 for n in joints)
