"""The robot apps talk to: parts from the profile, on a backend, through the safety layer."""

from __future__ import annotations

import math
from types import TracebackType
from typing import TypeVar

from romeo_sdk.errors import ConnectionLostError, RomeoError
from romeo_sdk.events import EventSink, NullEventSink
from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware
from romeo_sdk.interfaces.ground_truth import GroundTruth
from romeo_sdk.model import KinematicModel
from romeo_sdk.parts.arm import SafeArm
from romeo_sdk.parts.camera import Camera
from romeo_sdk.parts.clock import SupervisedClock
from romeo_sdk.parts.gripper import SafeGripper
from romeo_sdk.parts.head import SafeHead
from romeo_sdk.profiles.profile import ArmSpec, RobotProfile

P = TypeVar("P")


class Robot:
    """Parts by name (``robot.arm("right_arm")``, ``robot.arms``, ...) and by role (``robot.right_arm``,
    ``robot.left_hand``, ``robot.head``, ``robot.camera``), the clock, the kinematic model and the event sink.

    Use it as a context manager: connect on entry; on exit, even after Ctrl-C or
    an exception in the app, the arms stop and the hands keep their aperture.
    """

    def __init__(self, hardware: Hardware, uri: BackendURI, options: BackendOptions) -> None:
        self.uri = uri
        self.profile: RobotProfile = options.profile
        self.model: KinematicModel = options.model
        self.options = options
        self._hw = hardware
        self._connected = False
        self.arms: dict[str, SafeArm] = {}
        self.grippers: dict[str, SafeGripper] = {}
        self.heads: dict[str, SafeHead] = {}
        self.cameras: dict[str, Camera] = {}
        self.clock = SupervisedClock(hardware.clock, self.profile.control.tick)

    # parts are created on connect, once the backend can report joint states
    def connect(self) -> Robot:
        if self._connected:
            return self
        self._hw.connect()
        p, hw = self.profile, self._hw
        self.arms = {n: SafeArm(s, hw, self.model, p.control) for n, s in p.arms.items()}
        self.grippers = {n: SafeGripper(s, hw) for n, s in p.grippers.items()}
        self.heads = {n: SafeHead(s, hw, self.model, p.control) for n, s in p.heads.items()}
        self.cameras = {n: Camera(s, hw) for n, s in p.cameras.items()}
        self.clock.on_tick = [arm.on_tick for arm in self.arms.values()]
        self._connected = True
        return self

    def stop(self) -> None:
        """Stop every arm (braking, under a plan: see ``SafeArm.stop``); hands keep their aperture
        (dropping a held door is worse)."""
        for arm in self.arms.values():
            arm.stop()

    def _brake_and_halt(self) -> None:
        """Stop the arms and, under a braking plan, let their ramps run out (at most the plan's longest
        stop) before zeroing them: no tick follows a disconnect, so what is still braking then is halted."""
        try:
            self.stop()
            ticks = math.ceil(max((a.braking_time() for a in self.arms.values()), default=0.0) / self.clock.tick)
            for _ in range(ticks + 1):
                if not any(a.braking for a in self.arms.values()):
                    break
                self.clock.sleep(self.clock.tick)
        except ConnectionLostError:
            raise
        except Exception:  # a clock that fails now (a replay run out) must not keep the arms moving
            pass
        finally:
            lost: ConnectionLostError | None = None
            for arm in self.arms.values():
                try:
                    arm.halt()
                except ConnectionLostError as e:
                    lost = e
            if lost is not None:
                raise lost

    def disconnect(self) -> None:
        if not self._connected:
            return
        try:
            self._brake_and_halt()
        except ConnectionLostError:
            # nothing reaches a robot that is gone: its own side stops the arm (a lost client's
            # commands run out there), and the error that lost it has been raised already
            pass
        finally:
            self._connected = False
            self._hw.disconnect()

    def __enter__(self) -> Robot:
        return self.connect()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.disconnect()

    @property
    def parts(self) -> dict[str, SafeArm | SafeGripper | SafeHead | Camera]:
        return {**self.arms, **self.grippers, **self.heads, **self.cameras}

    @property
    def ground_truth(self) -> GroundTruth | None:
        """Simulator ground truth for evaluation and tests; ``None`` on robots and replays."""
        return self._hw.ground_truth()

    @property
    def hardware(self) -> Hardware:
        return self._hw

    @property
    def events(self) -> EventSink:
        """Where the app reports its phases, estimates and configuration (recorded, compared, or dropped)."""
        return self._hw.event_sink() or _NO_EVENTS

    # ------------------------------------------------------------- parts
    def arm(self, name: str) -> SafeArm:
        return self._part(self.arms, name, "arm")

    def gripper(self, name: str) -> SafeGripper:
        return self._part(self.grippers, name, "gripper")

    @property
    def right_arm(self) -> SafeArm:
        """The arm on the body's right (the profile's ``side``)."""
        return self.arm(self._side("right").name)

    @property
    def left_arm(self) -> SafeArm:
        return self.arm(self._side("left").name)

    @property
    def right_hand(self) -> SafeGripper:
        """The gripper of the right arm."""
        return self.gripper(self.profile.hand_of(self._side("right").name))

    @property
    def left_hand(self) -> SafeGripper:
        return self.gripper(self.profile.hand_of(self._side("left").name))

    @property
    def head(self) -> SafeHead:
        """The profile's (first) head."""
        return self._part(self.heads, next(iter(self.profile.heads), ""), "head")

    @property
    def camera(self) -> Camera:
        """The profile's (first) camera."""
        return self._part(self.cameras, next(iter(self.profile.cameras), ""), "camera")

    def _side(self, side: str) -> ArmSpec:
        arm = next((a for a in self.profile.arms.values() if a.side == side), None)
        if arm is None:
            raise RomeoError(f"robot '{self.profile.name}' has no arm on its {side}; it has "
                             f"{', '.join(self.profile.arms) or 'no arms'}")
        return arm

    def _part(self, table: dict[str, P], name: str, kind: str) -> P:
        if not self._connected:
            raise RomeoError(f"the robot's {kind} '{name}': connect the robot first (use `with open_robot(...)`)")
        if name not in table:
            raise RomeoError(f"robot '{self.profile.name}' has no {kind} '{name}'; it has "
                             f"{', '.join(table) or 'none'}")
        return table[name]


_NO_EVENTS = NullEventSink()
