"""The robot apps talk to: parts from the profile, on a backend, through the safety layer."""

from __future__ import annotations

from types import TracebackType
from typing import Any

from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware
from romeo_sdk.interfaces.ground_truth import GroundTruth
from romeo_sdk.model import KinematicModel
from romeo_sdk.parts.arm import SafeArm
from romeo_sdk.parts.camera import Camera
from romeo_sdk.parts.clock import SupervisedClock
from romeo_sdk.parts.gripper import SafeGripper
from romeo_sdk.parts.head import SafeHead
from romeo_sdk.profiles.profile import RobotProfile


class Robot:
    """Parts by name (``robot.right_arm``, ``robot.left_arm``, ``robot.right_hand``,
    ``robot.left_hand``, ``robot.head``, ``robot.camera``), the clock and the kinematic model.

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
        """Stop every arm; hands keep their aperture (dropping a held door is worse)."""
        for arm in self.arms.values():
            arm.stop()

    def disconnect(self) -> None:
        if not self._connected:
            return
        try:
            self.stop()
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
    def parts(self) -> dict[str, Any]:
        return {**self.arms, **self.grippers, **self.heads, **self.cameras}

    @property
    def ground_truth(self) -> GroundTruth | None:
        """Simulator ground truth for evaluation and tests; ``None`` on robots and replays."""
        return self._hw.ground_truth()

    @property
    def hardware(self) -> Hardware:
        return self._hw

    def __getattr__(self, name: str) -> Any:
        # Only called for attributes not found normally: resolve part names.
        if name.startswith("_"):
            raise AttributeError(name)
        for table in ("arms", "grippers", "heads", "cameras"):
            parts = self.__dict__.get(table, {})
            if name in parts:
                return parts[name]
        if not self.__dict__.get("_connected", False):
            raise AttributeError(f"'{name}': connect the robot first (use `with robot:`)")
        raise AttributeError(f"robot '{self.profile.name}' has no part '{name}'; "
                             f"it has {', '.join(self.parts)}")
