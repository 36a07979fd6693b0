"""RecordingHardware: the backend's interface, passed through, with everything it sees recorded.

It sits between the safety layer and the backend, so it records what the robot
was actually asked to do (the limited commands), on every backend alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from romeo_sdk.hardware import Hardware
from romeo_sdk.recording.recorder import Recorder


class RecordingHardware(Hardware):
    def __init__(self, inner: Hardware, recorder: Recorder, frames: Sequence[str] = ()) -> None:
        self.inner = inner
        self.recorder = recorder
        self.frames = tuple(frames)  # model frames (the hands) recorded with every camera frame
        self._last_joint_stamp: dict[tuple[str, ...], float] = {}
        self._last_frame: dict[str, int] = {}
        self._last_hand: dict[tuple[str, str], tuple[float, float | bool]] = {}
        # False pauses recording: every call still reaches the backend, nothing is logged
        # (a run recorded in parts; ``bench record`` alternates on and off in one loop)
        self.enabled = True

    @property
    def clock(self):  # type: ignore[override]
        return self.inner.clock

    @property
    def clock_step(self) -> float | None:  # type: ignore[override]
        return self.inner.clock_step

    @property
    def command_latency(self) -> float:  # type: ignore[override]
        return self.inner.command_latency

    def __getattr__(self, name: str):  # backend-specific extras (render_empty_ms, dt, ...)
        return getattr(self.inner, name)

    def connect(self) -> None:
        self.inner.connect()
        self.recorder.log_event("connected", self.inner.clock.now())

    def disconnect(self) -> None:
        try:
            self.recorder.log_event("disconnected", self.inner.clock.now())
        finally:
            self.inner.disconnect()
            self.stats = self.recorder.close()

    def read_joints(self, names: Sequence[str]):
        st = self.inner.read_joints(names)
        if not self.enabled:
            return st
        key = tuple(names)
        if self._last_joint_stamp.get(key) != st.stamp:  # once per instant, however often it is read
            self._last_joint_stamp[key] = st.stamp
            self.recorder.log_joints(st)
        return st

    def command_velocities(self, names: Sequence[str], velocities: np.ndarray) -> None:
        self.inner.command_velocities(names, velocities)
        if self.enabled:
            self.recorder.log_command("velocities", names, velocities, self.inner.clock.now())

    def command_positions(self, names: Sequence[str], targets: np.ndarray, speeds: np.ndarray) -> None:
        self.inner.command_positions(names, targets, speeds)
        if self.enabled:
            self.recorder.log_command("positions", names, targets, self.inner.clock.now(), kind="position")

    def command_hand(self, joint: str, fraction: float, speed: float) -> None:
        self.inner.command_hand(joint, fraction, speed)
        if self.enabled:
            self.recorder.log_command("hand", [joint], [fraction], self.inner.clock.now(), kind="position")

    def read_hand(self, joint: str) -> float:
        a = self.inner.read_hand(joint)
        self._log_hand(joint, "aperture", a)
        return a

    def hand_holding(self, joint: str) -> bool:
        h = self.inner.hand_holding(joint)
        self._log_hand(joint, "holding", h)
        return h

    def _log_hand(self, joint: str, field: str, value: float | bool) -> None:
        """What was read, once per instant or change, so a replay can answer the same question then."""
        if not self.enabled:
            return
        t = self.inner.clock.now()
        key = (joint, field)
        if self._last_hand.get(key) != (t, value):
            self._last_hand[key] = (t, value)
            self.recorder.log_hand(joint, t, **{field: value})

    def camera_intrinsics(self, camera: str, resolution: str):
        return self.inner.camera_intrinsics(camera, resolution)

    def read_rgbd(self, camera: str, resolution: str):
        frame = self.inner.read_rgbd(camera, resolution)
        if self.enabled and self._last_frame.get(camera) != frame.frame_id:
            self._last_frame[camera] = frame.frame_id
            self.recorder.log_rgbd(frame, camera, resolution)
            for name in self.frames:
                self.recorder.log_transform("base_link", name, self.inner.T_base_frame(name), frame.stamp)
        return frame

    def T_base_frame(self, frame: str) -> np.ndarray:
        return self.inner.T_base_frame(frame)

    def ground_truth(self):
        return self.inner.ground_truth()

    def event_sink(self) -> Recorder:
        """The app's events are recorded beside what the robot saw."""
        return self.recorder

    def replay_report(self):
        return self.inner.replay_report()
