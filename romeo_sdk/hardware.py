"""What a backend plugin implements: joint-name addressed state and command interfaces.

Backends never hand parts to apps. ``romeo_sdk.robot.Robot`` builds the parts
(``robot.right_arm`` ...) on top of a ``Hardware`` and puts the safety layer in
between, so no backend can bypass it (the ros2_control split between hardware
interfaces and controllers). Commands reaching a ``Hardware`` are already
validated and limited.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame
from romeo_sdk.interfaces.clock import Clock
from romeo_sdk.interfaces.ground_truth import GroundTruth
from romeo_sdk.interfaces.joints import JointState
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile

if TYPE_CHECKING:
    from romeo_sdk.events import EventSink
    from romeo_sdk.recording.compare import ReplayReport


@dataclass(frozen=True)
class BackendURI:
    """A parsed backend URI: ``pybullet?gui=1``, ``replay:run.mcap``, ``naoqi://host:port``."""

    raw: str
    scheme: str
    target: str = ""  # path or host:port, whatever follows the scheme
    query: dict[str, str] = field(default_factory=dict)

    def flag(self, key: str, default: bool = False) -> bool:
        v = self.query.get(key)
        return default if v is None else v.lower() in ("1", "true", "yes", "on")


@dataclass
class BackendOptions:
    """What an app asks of any backend; a backend ignores what cannot apply to it
    (a real robot has no door spec, a replay has no seed)."""

    profile: RobotProfile
    model: KinematicModel
    seed: int = 0
    world: Any = None  # a DoorSpec for simulators
    extra: dict[str, Any] = field(default_factory=dict)


class Hardware(ABC):
    """One connected robot, as a backend exposes it."""

    clock: Clock
    # the fixed step of a lock-step clock (a simulator's physics step), None for wall-clock robots:
    # a recording keeps it so that its replay's clock lands on the same instants, bit for bit
    clock_step: float | None = None
    # s from a velocity command to the first joint reading that shows it (0: the next reading does, as
    # in a lock-step simulator). A robot whose readings lag its commands (NAOqi's position servos,
    # its cycles, the network) says by how much, and the control loops predict across it
    command_latency: float = 0.0

    @abstractmethod
    def connect(self) -> None: ...

    @abstractmethod
    def disconnect(self) -> None: ...

    @abstractmethod
    def read_joints(self, names: Sequence[str]) -> JointState: ...

    @abstractmethod
    def command_velocities(self, names: Sequence[str], velocities: np.ndarray) -> None:
        """Hold these joint velocities until the next call (already limited by the core)."""

    @abstractmethod
    def command_positions(self, names: Sequence[str], targets: np.ndarray, speeds: np.ndarray) -> None:
        """Move joints to targets at the given speeds (rad/s), non-blocking."""

    @abstractmethod
    def command_hand(self, joint: str, fraction: float, speed: float) -> None: ...

    @abstractmethod
    def read_hand(self, joint: str) -> float: ...

    @abstractmethod
    def hand_holding(self, joint: str) -> bool: ...

    @abstractmethod
    def camera_intrinsics(self, camera: str, resolution: str) -> CameraIntrinsics: ...

    @abstractmethod
    def read_rgbd(self, camera: str, resolution: str) -> RGBDFrame: ...

    #: what the backend was created with (``Backend.create``); the default ``T_base_frame`` uses its model
    options: BackendOptions

    def T_base_frame(self, frame: str) -> np.ndarray:
        """Pose of a model frame in the robot base frame: forward kinematics of the measured joints.

        A backend only overrides this where it knows better (a simulator's own
        link poses); a new backend needs nothing but joints, commands, hands
        and cameras.
        """
        fk = self.__dict__.get("_fk_default")
        if fk is None:
            fk = self.__dict__["_fk_default"] = _MeasuredFK(self.options)
        return fk.T_base_frame(self, frame)

    def ground_truth(self) -> GroundTruth | None:
        """Simulators override this; robots and replays have none."""
        return None

    def event_sink(self) -> EventSink | None:
        """Where the app's events go on this backend (a recorder, a replay's comparison), if anywhere."""
        return None

    def replay_report(self) -> ReplayReport | None:
        """How a re-run compared with its recording, on a replay; ``None`` elsewhere."""
        return None


class _MeasuredFK:
    """Forward kinematics of a hardware's measured joints, computed once per clock instant."""

    def __init__(self, options: BackendOptions) -> None:
        from romeo_sdk.control.ik import KinematicIK

        self.ik = KinematicIK(options.model)
        # every joint a part commands, which every backend serves; the others stay at the model's neutral
        self.names = tuple(n for n in options.profile.controlled_joints() if n in options.model.joints)
        self.stamp: float | None = None

    def T_base_frame(self, hw: Hardware, frame: str) -> np.ndarray:
        from romeo_sdk.errors import CommandError

        now = hw.clock.now()
        if self.stamp != now:
            st = hw.read_joints(self.names)
            self.ik.set(dict(zip(st.names, st.position, strict=True)))
            self.stamp = now
        if not self.ik.model.existFrame(frame):
            raise CommandError(f"unknown frame '{frame}'")
        return self.ik.T_base(frame)


@dataclass(frozen=True)
class Simulation:
    """A simulated robot served for an evaluation: the URI that drives it, and the judge's view of its world.

    ``ground_truth`` is ``None`` where the robot opened on ``uri`` carries its
    own (an in-process simulator); a robot behind a protocol (the NAOqi stub)
    has none, and the judge reads the server's world instead.
    """

    uri: str
    ground_truth: GroundTruth | None = None


class Backend(ABC):
    """The factory an entry point of the ``romeo_sdk.backends`` group names."""

    name: str = ""
    description: str = ""
    available: bool = True  # False for registered placeholders

    @abstractmethod
    def create(self, uri: BackendURI, options: BackendOptions) -> Hardware: ...

    #: whether ``simulate`` serves a simulated robot (an evaluation may then run on this backend)
    simulates: bool = False

    def simulate(self, uri: BackendURI, options: BackendOptions) -> AbstractContextManager[Simulation]:
        """A simulated robot of this backend's kind, serving ``options.world``, for as long as the block runs."""
        from romeo_sdk.errors import BackendUnavailableError

        raise BackendUnavailableError(f"backend '{self.name}' serves no simulated robot to evaluate on")
