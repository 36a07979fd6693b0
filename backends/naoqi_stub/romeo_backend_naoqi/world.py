"""The world a NAOqi stub drives: the simulator SDK's HAL, as an interface a third party can implement.

Once per motion cycle the stub hands the world the actuator values of its
stiff joints, lets ``dt`` of world time pass, and reads back the joint
sensors; a client's ``getImageRemote`` asks it for a camera buffer. That is
all a simulator has to offer to be driven by any NAOqi client: write a
``World`` and pass it to ``StubServer``.

Calls come from two threads (the motion cycle and the video service), always
under the server's world lock, so an implementation needs no locking of its own.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile


@dataclass(frozen=True)
class JointInfo:
    """One joint the world serves: limits in rad and rad/s, torque in N m (NAOqi's ``getLimits`` row)."""

    name: str
    lower: float
    upper: float
    velocity: float
    effort: float
    hand: bool = False  # a one-value hand (0 closed, 1 open), the others being its mimic fingers

    def clip(self, q: float) -> float:
        return min(self.upper, max(self.lower, q))


def profile_joints(profile: RobotProfile, model: KinematicModel, names: tuple[str, ...]) -> dict[str, JointInfo]:
    """``names`` with the model's limits; a hand's speed is its gripper's (URDFs give hands none)."""
    hands = {g.joint: g.speed for g in profile.grippers.values()}
    out = {}
    for n in names:
        j = model.joints[n]
        vel = hands.get(n, j.velocity)
        out[n] = JointInfo(n, j.lower, j.upper, vel, j.effort, hand=n in hands)
    return out


class World(ABC):
    """A robot body the stub's motion layer drives (see the module docstring)."""

    #: every joint the world serves, in the order ``getBodyNames("Body")`` lists them
    joints: dict[str, JointInfo]
    #: whether its calls may come from several threads at once (else the stub serialises them)
    thread_safe: bool = False

    @abstractmethod
    def start(self) -> None:
        """Load the world; joints read back where the robot starts."""

    @abstractmethod
    def close(self) -> None: ...

    @abstractmethod
    def read_sensors(self) -> dict[str, float]:
        """Measured angle (rad, or aperture for a hand) of every joint in ``joints``."""

    @abstractmethod
    def write_actuators(self, values: Mapping[str, float], dt: float) -> None:
        """The actuator values for the next ``dt``; a joint left out has stiffness 0 this cycle."""

    @abstractmethod
    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of world time pass."""

    def cycle(self, values: Mapping[str, float], dt: float) -> dict[str, float]:
        """One motion cycle: actuators written, ``dt`` passed, sensors read (one call, for a remote world)."""
        self.write_actuators(values, dt)
        self.advance(dt)
        return self.read_sensors()

    @abstractmethod
    def image(self, camera: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """The profile camera's view now: RGB uint8 HxWx3 and depth float32 HxW (m along the
        optical axis, NaN where the sensor has none)."""

    def ground_truth(self, name: str) -> object:
        """The answer of the simulator's ``GroundTruth.<name>()`` as plain data (lists, numbers, bools),
        for a judge; the ``naoqi://`` backend never asks. Most worlds have none."""
        from romeo_sdk.errors import CommandError

        raise CommandError(f"this world ({type(self).__name__}) keeps no ground truth")


class KinematicWorld(World):
    """No physics: a stiff joint is where its actuator says; cameras see a flat wall.

    The old simulator SDK's "virtual robot": the fast world for protocol tests
    and the transport benchmark. Its image is a textured plane at
    ``wall_distance``, rendered once per size, so a frame costs nothing but
    its copy.
    """

    def __init__(self, profile: RobotProfile, model: KinematicModel, wall_distance: float = 1.2) -> None:
        names = [n for n, j in model.joints.items() if j.type in ("revolute", "continuous") and j.mimic is None]
        self.joints = profile_joints(profile, model, tuple(names))
        self.profile = profile
        self.wall = wall_distance
        self.q: dict[str, float] = {}
        self._images: dict[tuple[str, int, int], tuple[np.ndarray, np.ndarray]] = {}
        self.time = 0.0

    def start(self) -> None:
        start = self.profile.postures.get("rest", {})
        self.q = {n: j.clip(start.get(n, min(max(0.0, j.lower), j.upper))) for n, j in self.joints.items()}

    def close(self) -> None:
        self._images.clear()

    def read_sensors(self) -> dict[str, float]:
        return dict(self.q)

    def write_actuators(self, values: Mapping[str, float], dt: float) -> None:
        for n, v in values.items():
            self.q[n] = self.joints[n].clip(float(v))

    def advance(self, dt: float) -> None:
        self.time += dt

    def image(self, camera: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        key = (camera, width, height)
        if key not in self._images:
            v, u = np.mgrid[0:height, 0:width]
            check = (((u * 8) // width + (v * 6) // height) % 2).astype(np.uint8)
            rgb = np.stack([60 + 140 * check, (u * 255 // max(1, width - 1)).astype(np.uint8),
                            (v * 255 // max(1, height - 1)).astype(np.uint8)], axis=-1).astype(np.uint8)
            depth = np.full((height, width), self.wall, np.float32)
            self._images[key] = (rgb, depth)
        return self._images[key]
