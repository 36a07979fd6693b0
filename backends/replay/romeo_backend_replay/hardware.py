"""ReplayHardware: a recording behind the ``Hardware`` interface.

Sensors answer with what was recorded at, or last before, the replay clock's
instant: joint states, hand aperture and grasp, camera frames (bit for bit,
with their recorded pose and intrinsics). Commands move nothing; each is held
to the recorded one in the same place of its stream (``Expectation``), and so
are the app's phase events and estimates, which reach the robot's event sink
(``event_sink``) as they would reach a recorder. Asking for data past the recording's end raises
``ReplayEndedError``, the replay's "lost connection".
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from romeo_sdk.errors import CommandError, ReplayEndedError
from romeo_sdk.hardware import BackendOptions, Hardware
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame
from romeo_sdk.interfaces.joints import JointState
from romeo_sdk.parts.camera import intrinsics_for
from romeo_sdk.recording.compare import Expectation, ReplayReport
from romeo_sdk.recording.reader import Recording
from romeo_sdk.recording.recorder import RecordingError

from .clock import ReplayClock

END_GRACE_NS = 50_000_000  # a re-run may look 50 ms past the last message (the tap's final reads)


class ReplayHardware(Hardware):
    def __init__(self, path: str | Path, options: BackendOptions, speed: float = 0.0, tolerance: float = 0.0) -> None:
        self.options = options
        self.recording = Recording.load(path)
        rec = self.recording
        robot = rec.metadata.get("romeo", {}).get("robot")
        if robot is not None and robot != options.profile.name:
            raise RecordingError(f"{path} was recorded on robot '{robot}'; open it with profile='{robot}', "
                                 f"not '{options.profile.name}'")
        self.clock_step = rec.clock_step
        self.command_latency = rec.command_latency
        exact = self.clock_step is not None and not rec.dropped() and all(
            s.values[0].depth_encoding == "32FC1" for s in rec.frames.values() if len(s))
        self.expect = Expectation(rec, exact, tolerance)
        self.speed = speed
        self.clock = ReplayClock(self.clock_step, speed)
        self._frame_cache: dict[tuple[str, str], tuple[int, RGBDFrame]] = {}
        self._fk = None
        self._fk_ns: int | None = None
        self._joints_ns: int | None = None
        self._joints_cache: dict[tuple[str, ...], JointState] = {}

    # ----------------------------------------------------------- lifecycle
    def connect(self) -> None:
        self.clock.start_at((self.recording.start_ns or 0) / 1e9)

    def disconnect(self) -> None:
        """Nothing to release: the recording stays readable for the report."""

    def event_sink(self) -> Expectation:
        """The app's events and estimates are compared with the recorded ones, not written."""
        return self.expect

    def replay_report(self) -> ReplayReport:
        notes = []
        if self.recording.note and not self.recording.complete:
            notes.append(self.recording.note)
        if self.recording.dropped():
            notes.append(f"the recorder dropped {self.recording.dropped()} messages")
        if self.recording.skipped:
            notes.append(f"undecodable messages skipped: {self.recording.skipped}")
        return self.expect.report("; ".join(notes))

    # ------------------------------------------------------------- helpers
    def _now_ns(self) -> int:
        ns = round(self.clock.now() * 1e9)
        end = self.recording.end_ns or 0
        if ns > end + END_GRACE_NS:
            if self.expect.ended_at_s is None:
                self.expect.ended_at_s = ns / 1e9
            raise ReplayEndedError(f"the replay reached the end of {self.recording.path} ({end / 1e9:.3f} s); "
                                   f"the re-run asked for data at {ns / 1e9:.3f} s")
        return ns

    def _stamp(self, ns_sample: int, ns_now: int, recorded: float) -> float:
        # on the recorded instant, the clock's own float is the one the live run saw
        return self.clock.now() if ns_sample == ns_now else recorded

    # ---------------------------------------------------------- interfaces
    def read_joints(self, names: Sequence[str]) -> JointState:
        ns = self._now_ns()
        key = tuple(names)
        if self._joints_ns != ns:
            self._joints_ns, self._joints_cache = ns, {}
        hit = self._joints_cache.get(key)
        if hit is not None:  # the parts read the same joints several times per tick
            return JointState(key, hit.position.copy(), hit.velocity.copy(), hit.stamp)
        q, v, stamp = np.empty(len(names)), np.empty(len(names)), None
        for i, n in enumerate(names):
            series = self.recording.joints.get(n)
            if series is None:
                raise CommandError(f"the recording has no state of joint '{n}'")
            sample = series.at(ns)
            if sample is None:
                raise ReplayEndedError(f"no state of '{n}' was recorded before {ns / 1e9:.3f} s")
            t, q[i], v[i] = sample[1]
            stamp = self._stamp(sample[0], ns, t) if stamp is None else stamp
        st = JointState(key, q, v, stamp if stamp is not None else self.clock.now())
        self._joints_cache[key] = JointState(key, q.copy(), v.copy(), st.stamp)
        return st

    def command_velocities(self, names: Sequence[str], velocities: np.ndarray) -> None:
        self.expect.command("velocities", list(names), velocities, self.clock.now())

    def command_positions(self, names: Sequence[str], targets: np.ndarray, speeds: np.ndarray) -> None:
        self.expect.command("positions", list(names), targets, self.clock.now())

    def command_hand(self, joint: str, fraction: float, speed: float) -> None:
        self.expect.command("hand", [joint], [fraction], self.clock.now())

    def _hand(self, joint: str, table: dict, what: str):
        ns = self._now_ns()
        series = table.get(joint)
        sample = series.at(ns) if series is not None else None
        if sample is None:
            raise CommandError(f"the recording has no {what} of hand '{joint}' at {ns / 1e9:.3f} s "
                               f"(recordings older than hand states cannot drive a gripper)")
        return sample[1]

    def read_hand(self, joint: str) -> float:
        return self._hand(joint, self.recording.hands, "aperture")

    def hand_holding(self, joint: str) -> bool:
        return self._hand(joint, self.recording.holding, "grasp state")

    def camera_intrinsics(self, camera: str, resolution: str) -> CameraIntrinsics:
        series = self.recording.frames.get((camera, resolution))
        if series:
            return _intrinsics(series.values[0].intrinsics)
        if camera not in self.options.profile.cameras:
            raise CommandError(f"unknown camera '{camera}'")
        return intrinsics_for(self.options.profile.cameras[camera], resolution)

    def read_rgbd(self, camera: str, resolution: str) -> RGBDFrame:
        ns = self._now_ns()
        series = self.recording.frames.get((camera, resolution))
        sample = series.at(ns) if series is not None else None
        if sample is None:
            have = sorted({r for c, r in self.recording.frames if c == camera})
            raise ReplayEndedError(f"no {resolution} frame of '{camera}' was recorded before {ns / 1e9:.3f} s "
                                   f"(the recording has {', '.join(have) or 'no frames'})")
        cached = self._frame_cache.get((camera, resolution))
        if cached is not None and cached[0] == sample[0]:
            return cached[1]
        f = sample[1]
        k = _intrinsics(f.intrinsics)
        rgb = np.frombuffer(f.rgb, np.uint8).reshape(k.height, k.width, 3).copy()
        if f.depth_encoding == "32FC1":
            depth = np.frombuffer(f.depth, "<f4").reshape(k.height, k.width).astype(np.float32)
        else:  # millimetres, 0 = invalid
            mm = np.frombuffer(f.depth, "<u2").reshape(k.height, k.width)
            depth = np.where(mm > 0, mm / 1000.0, np.nan).astype(np.float32)
        frame = RGBDFrame(rgb, depth, f.stamp, f.frame_id, k, f.T_base_camera.copy())
        self._frame_cache[(camera, resolution)] = (sample[0], frame)
        return frame

    def T_base_frame(self, frame: str) -> np.ndarray:
        """Forward kinematics of the recorded joint states (a replay has no simulator to ask)."""
        from romeo_sdk.control.ik import KinematicIK

        ns = self._now_ns()
        if self._fk is None:
            self._fk = KinematicIK(self.options.model)
        if self._fk_ns != ns:
            q = {}
            for n, series in self.recording.joints.items():
                sample = series.at(ns)
                if sample is not None:
                    q[n] = sample[1][1]
            self._fk.set(q)  # names the model lacks are skipped
            self._fk_ns = ns
        if not self._fk.model.existFrame(frame):
            raise CommandError(f"unknown frame '{frame}'")
        return self._fk.T_base(frame)


def _intrinsics(k: dict[str, float]) -> CameraIntrinsics:
    return CameraIntrinsics(int(k["width"]), int(k["height"]), k["fx"], k["fy"], k["cx"], k["cy"],
                            k["min_range"], k["max_range"])
