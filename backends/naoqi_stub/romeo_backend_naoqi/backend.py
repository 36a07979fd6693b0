"""The ``naoqi://HOST:PORT`` backend: a ``Hardware`` over libqi that uses only documented NAOqi 2.x calls,
so it drives a real ROMEO (or Pepper) as it drives ``romeo naoqi-stub``.

NAOqi has no joint-velocity API. A velocity ``v`` becomes, for each joint, a
target two robot cycles ahead on the commanded path at the joint's own speed
fraction, ``setAngles(j, ref + v lead, |v| / v_max)``, moved on at each command
and each cycle the app sleeps (``velocity.py``): the joint runs at ``|v|``
while the app keeps its period, waits where the app left it when the app is
late, and stops within ``|v| lead`` of where it was when a client drops out
(the 2017 code aimed at the joint's limit instead, where a lost client's arm
then went). No target strays more than ``|v|`` times the profile's
``naoqi.velocity_horizon`` from the joint.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Sequence
from contextlib import AbstractContextManager
from typing import Any
from urllib.parse import urlparse

import numpy as np

from romeo_sdk.errors import BackendUnavailableError, CommandError, ConnectionLostError, ProfileError
from romeo_sdk.hardware import Backend as _Backend
from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware, Simulation
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame
from romeo_sdk.interfaces.joints import JointState
from romeo_sdk.parts.arm import margined_limits
from romeo_sdk.parts.camera import T_frame_optical, intrinsics_for
from romeo_sdk.wall_clock import WallClock, checked_duration

from .naoqi_api import K_DEPTH, K_RGB, decode_depth_mm, resolution_of
from .velocity import MIN_FRACTION, VelocityEmulator

DEFAULT_PORT = 9559
HOLD_GAP = 0.08  # a hand whose sensor stays this far above its closing command holds something
HAND_STILL = 0.05  # aperture per s below which a hand has stopped closing
IMAGE_TIMEOUT = 10.0  # s an image may take before the robot counts as lost
SUBSCRIBER = "romeo_sdk"
VELOCITY_WINDOW = 0.03  # s: joint speeds come from readings at least this far apart
VELOCITY_LEAD_CYCLES = 2  # a velocity's target leads its reference by this many robot cycles
STALE_WINDOW = 3 * VELOCITY_WINDOW  # s: readings further apart than this give no speed
PROBE_TIMEOUT = 5.0  # s a robot's port may take to accept a TCP connection
PROBE_SETTLE = 0.1  # s waited after the probe (several of the stub's 20 ms looks at its sockets)


def unreachable(host: str, port: int, timeout: float = PROBE_TIMEOUT) -> str | None:
    """Why nothing accepts a TCP connection at ``host:port``, or None if something does.

    Asked with a plain socket before libqi connects: once pinocchio's libraries are loaded (romeo_sdk
    loads them), libqi's own connect-failure path hangs or crashes the process (its boost 1.83 and
    theirs, 1.89, share asio's and locale's process-unique symbols), so it must never be taken.
    """
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return None
    except OSError as e:
        return e.strerror or type(e).__name__


def parse_target(target: str) -> tuple[str, int]:
    """``HOST[:PORT]`` of ``naoqi://HOST:PORT`` (NAOqi's port 9559 when none is given)."""
    u = urlparse("tcp://" + target)
    try:
        port = u.port or DEFAULT_PORT
    except ValueError:
        raise CommandError(f"naoqi://{target}: the port must be a number (naoqi://127.0.0.1:9559)") from None
    if not u.hostname:
        raise CommandError("naoqi:// needs a host: naoqi://127.0.0.1:9559 (a stub) or naoqi://ROBOT_IP:9559")
    return u.hostname, port


def _latency(uri: BackendURI, default: float) -> float:
    """``naoqi://HOST?latency=S``: the robot's own (``romeo bench naoqi`` measures a stub's), else the
    profile's."""
    raw = uri.query.get("latency")
    if raw is None:
        return default
    try:
        s = float(raw)
    except ValueError:
        s = float("nan")
    if not 0.0 <= s <= 0.2:
        raise CommandError(f"naoqi://...?latency={raw}: seconds in [0, 0.2] (0.03 suits the stub)")
    return s


class NaoqiHardware(Hardware):
    clock_step = None  # wall time

    def __init__(self, uri: BackendURI, options: BackendOptions) -> None:
        self.uri, self.options = uri, options
        self.profile, self.model = options.profile, options.model
        self.host, self.port = parse_target(uri.target)
        self.url = f"tcp://{self.host}:{self.port}"
        self.clock = _HeldVelocityClock(self)
        self.horizon = self.profile.naoqi.velocity_horizon
        self.command_latency = _latency(uri, self.profile.naoqi.command_latency)
        self.session: Any = None
        self._lost = False
        self._vmax: dict[str, float] = {}
        self._handles: dict[tuple[int, str], str] = {}
        self._frame_id = 0
        self._joints = self.profile.controlled_joints()
        self._sensed: tuple[float, dict[str, float]] | None = None
        self._speed_ref: tuple[float, dict[str, float]] | None = None
        self._speeds: dict[str, float] = {}
        self._hand_cmd: dict[str, float] = {}
        self._sent = 0.0  # clock time the velocity setpoints were last sent

    # ----------------------------------------------------------- lifecycle
    def connect(self) -> None:
        import qi

        from . import quiet_qi

        quiet_qi()
        why = unreachable(self.host, self.port)
        if why is not None:
            raise BackendUnavailableError(
                f"no NAOqi robot answers at {self.url} ({why}); start one with "
                f"`romeo naoqi-stub --listen {self.url}`, or check the robot's address")
        # a robot that watches its connections (the stub) may take the probe's closing for a client
        # gone, and stop what moves: let that happen before this client moves anything
        time.sleep(PROBE_SETTLE)
        self.session = qi.Session()
        try:
            self.session.connect(self.url)
        except RuntimeError as e:
            raise BackendUnavailableError(
                f"no NAOqi robot answers at {self.url} ({str(e).splitlines()[0]}); start one with "
                f"`romeo naoqi-stub --listen {self.url}`, or check the robot's address") from None
        self.session.disconnected.connect(self._on_lost)
        try:
            self.motion = self.session.service("ALMotion")
            self.video = self.session.service("ALVideoDevice")
        except RuntimeError as e:
            raise BackendUnavailableError(f"{self.url} serves no ALMotion/ALVideoDevice: {e}") from None
        body = set(self._call(self.motion.getBodyNames, "Body"))
        names = self.profile.controlled_joints()
        missing = [n for n in names if n not in body]
        if missing:
            raise ProfileError(f"the robot at {self.url} has no joints {', '.join(missing)}: is it a "
                               f"{self.profile.name}? (choose the profile that matches it)")
        for n in names:
            row = self._call(self.motion.getLimits, n)[0]
            self._vmax[n] = float(row[2]) if row[2] > 0 else self._hand_speed(n)
        self._velocity = VelocityEmulator(self._vmax, self.horizon,
                                          lead=VELOCITY_LEAD_CYCLES * self.profile.naoqi.cycle)
        # a velocity's target runs ahead of the joint: left unclipped, a client that hangs near a limit would send
        # the joint through the safety layer's margin, into the robot's own limit
        lim = margined_limits(self.model, tuple(names), self.profile.control)
        self._bounds = {n: (float(lo), float(hi)) for n, lo, hi in zip(names, lim.lower, lim.upper, strict=True)}
        if not self._call(self.motion.robotIsWakeUp):
            self._call(self.motion.wakeUp)
        self.clock.restart()

    def _hand_speed(self, joint: str) -> float:
        return next((g.speed for g in self.profile.grippers.values() if g.joint == joint), 1.0)

    def _on_lost(self, *_: object) -> None:
        self._lost = True

    def disconnect(self) -> None:
        if self.session is None:
            return
        try:
            if not self._lost:
                for h in self._handles.values():
                    self.video.unsubscribe(h)
        except RuntimeError:
            pass
        finally:
            self._handles.clear()
            self.session.close()
            self.session = None

    def _call(self, fn: Any, *args: Any) -> Any:
        """A NAOqi call; the robot's refusal is a ``CommandError``, a dead link a ``ConnectionLostError``."""
        if self._lost or self.session is None:
            raise ConnectionLostError(f"the connection to {self.url} is lost; the robot's side stops the arm "
                                      "within the velocity horizon. Reconnect (open the robot again)")
        try:
            return fn(*args)
        except RuntimeError as e:
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            if self._lost or not self.session.isConnected():
                self._lost = True
                raise ConnectionLostError(f"lost the connection to {self.url} ({msg})") from None
            raise CommandError(f"the robot at {self.url} refused the call: {msg}") from None

    def _wait(self, futures: list[Any]) -> None:
        for f in futures:
            self._call(f.value)

    # ---------------------------------------------------------------- joints
    def _sensors(self) -> dict[str, float]:
        """Every controlled joint's angle, read once per robot cycle (a robot's sensors change no faster)."""
        now = self.clock.now()
        if self._sensed is None or now - self._sensed[0] >= self.profile.naoqi.cycle:
            q = self._call(self.motion.getAngles, list(self._joints), True)
            self._sensed = (now, dict(zip(self._joints, (float(x) for x in q), strict=True)))
            # NAOqi reports no joint speed: the difference over the last VELOCITY_WINDOW (or a little more).
            # After an idle gap the difference would be the gap's average, not the speed now: read again
            # one window later instead
            if self._speed_ref is None or now - self._speed_ref[0] > STALE_WINDOW:
                self._speed_ref = self._sensed
                time.sleep(VELOCITY_WINDOW)
                now = self.clock.now()
                q = self._call(self.motion.getAngles, list(self._joints), True)
                self._sensed = (now, dict(zip(self._joints, (float(x) for x in q), strict=True)))
            if now - self._speed_ref[0] >= VELOCITY_WINDOW:
                t0, q0 = self._speed_ref
                self._speeds = {n: (v - q0[n]) / (now - t0) for n, v in self._sensed[1].items()}
                self._speed_ref = self._sensed
        return self._sensed[1]

    def read_joints(self, names: Sequence[str]) -> JointState:
        try:
            s = self._sensors()
            q = np.array([s[n] for n in names])
        except KeyError as e:
            raise CommandError(f"unknown joint {e}; this backend serves {', '.join(self._joints)}") from None
        v = np.array([self._speeds.get(n, 0.0) for n in names])
        return JointState(tuple(names), q, v, self._sensed[0])

    def command_velocities(self, names: Sequence[str], velocities: np.ndarray) -> None:
        """Held until the next call: the clock's sleep moves the targets on while time passes."""
        self._velocity.command(self.clock.now(), names, velocities, self._sensors())
        self._send()

    def refresh(self) -> None:
        """The held velocities' targets moved on to now, where half a robot cycle has passed since they
        were sent (the clock calls this while the app sleeps)."""
        if self._velocity.moving and self.clock.now() - self._sent >= self.profile.naoqi.cycle / 2:
            self._velocity.advance(self.clock.now(), self._sensors())
            self._send()

    def _send(self) -> None:
        self._sent = self.clock.now()
        self._wait([self._async(n, min(self._bounds[n][1], max(self._bounds[n][0], q)), f)
                    for n, q, f in self._velocity.setpoints()])

    def _async(self, joint: str, target: float, fraction: float) -> Any:
        if self._lost:
            raise ConnectionLostError(f"the connection to {self.url} is lost")
        try:
            return self.motion.setAngles(joint, target, fraction, _async=True)
        except RuntimeError as e:
            self._lost = not self.session.isConnected()
            raise ConnectionLostError(f"lost the connection to {self.url} ({e})") from None

    def command_positions(self, names: Sequence[str], targets: np.ndarray, speeds: np.ndarray) -> None:
        self._velocity.command(self.clock.now(), names, np.zeros(len(names)), self._sensors())
        self._velocity.setpoints()  # these joints leave velocity control
        self._wait([self._async(n, float(q), min(1.0, max(MIN_FRACTION, float(s) / self._vmax[n])))
                    for n, q, s in zip(names, targets, speeds, strict=True)])

    # ----------------------------------------------------------------- hands
    def command_hand(self, joint: str, fraction: float, speed: float) -> None:
        self._hand_cmd[joint] = float(fraction)
        self._wait([self._async(joint, float(fraction), min(1.0, max(MIN_FRACTION, speed / self._vmax[joint])))])

    def read_hand(self, joint: str) -> float:
        return self._sensors()[joint]

    def hand_holding(self, joint: str) -> bool:
        """As on a real hand: commanded closed, it stopped short of closing (still, and open by more
        than ``HOLD_GAP`` above the command): it closed on something."""
        cmd = self._hand_cmd.get(joint)
        if cmd is None or cmd >= 0.5:
            return False
        got = self._sensors()[joint]
        return got - cmd > HOLD_GAP and abs(self._speeds.get(joint, 0.0)) < HAND_STILL

    # ---------------------------------------------------------------- camera
    def camera_intrinsics(self, camera: str, resolution: str) -> CameraIntrinsics:
        return intrinsics_for(self.profile.cameras[camera], resolution)

    def _handle(self, index: int, colorspace: int, resolution: str, camera: str) -> str:
        key = (index, resolution)
        if key not in self._handles:
            w, h = self.camera_intrinsics(camera, resolution).width, self.camera_intrinsics(camera, resolution).height
            self._handles[key] = self._call(self.video.subscribeCamera, SUBSCRIBER, index, resolution_of(w, h),
                                            colorspace, 30)
        return self._handles[key]

    def read_rgbd(self, camera: str, resolution: str) -> RGBDFrame:
        spec = self.profile.cameras[camera]
        k = self.camera_intrinsics(camera, resolution)
        nq = self.profile.naoqi
        hc = self._handle(nq.color_camera, K_RGB, resolution, camera)
        hd = self._handle(nq.depth_camera, K_DEPTH, resolution, camera)
        try:
            fc = self.video.getImageRemote(hc, _async=True)
            fd = self.video.getImageRemote(hd, _async=True)
        except RuntimeError as e:
            self._lost = True
            raise ConnectionLostError(f"lost the connection to {self.url} ({e})") from None
        # held velocities go on while the images come (time passes on a robot), as they would in a sleep
        t_end = time.monotonic() + IMAGE_TIMEOUT
        while not (fc.isFinished() and fd.isFinished()) and time.monotonic() < t_end:
            time.sleep(self.profile.naoqi.cycle)
            self.refresh()
        if not (fc.isFinished() and fd.isFinished()):
            raise ConnectionLostError(f"the robot at {self.url} sent no image within {IMAGE_TIMEOUT:.0f} s")
        color, depth = self._call(fc.value), self._call(fd.value)
        T_base_cam = self.T_base_frame(spec.frame) @ T_frame_optical(spec)
        for img in (color, depth):
            if img is None or (img[0], img[1]) != (k.width, k.height):
                raise ConnectionLostError(f"the robot at {self.url} sent no {k.width}x{k.height} image")
        rgb = np.frombuffer(bytes(color[6]), np.uint8).reshape(k.height, k.width, 3).copy()
        d = decode_depth_mm(bytes(depth[6]), k.width, k.height)
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
        self._frame_id += 1
        return RGBDFrame(rgb, d, self.clock.now(), self._frame_id, k, T_base_cam)


class _HeldVelocityClock(WallClock):
    """Wall time; while it passes, held velocities' targets move on once per robot cycle.

    Time passes for an app only inside ``sleep``, so an app that hangs, or
    dies, stops refreshing, and every moving joint stops within its lead.
    """

    def __init__(self, hw: NaoqiHardware) -> None:
        super().__init__()
        self._hw = hw

    def sleep(self, dt: float) -> None:
        end = self.now() + checked_duration(dt)
        while True:
            left = end - self.now()
            if left <= 0:
                return
            self._hw.refresh()  # before each cycle of sleep: the targets cover it, and the app's next tick
            time.sleep(min(left, self._hw.profile.naoqi.cycle))


class Backend(_Backend):
    name = "naoqi"
    description = "a NAOqi robot, real or romeo naoqi-stub, over libqi (naoqi://HOST:PORT)"
    available = True
    simulates = True

    def create(self, uri: BackendURI, options: BackendOptions) -> Hardware:
        return NaoqiHardware(uri, options)

    def simulate(self, uri: BackendURI, options: BackendOptions) -> AbstractContextManager[Simulation]:
        """A ``romeo naoqi-stub`` serving ``options.world`` on a free loopback port (an evaluation's door)."""
        from .simulation import stub_simulation

        return stub_simulation(uri, options)
