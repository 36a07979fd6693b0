"""``romeo bench naoqi``: the NAOqi protocol on loopback, with libqi's own floor measured in the same run.

Wall-clock time is read here, in the benchmark, never in control logic.
Everything runs on 127.0.0.1, in one run (these machines are noisy: compare
ratios, not absolute figures across runs):

- ``<method>_call_ms_median``/``_p99``: ``setAngles`` (the seven arm joints at
  their current command: nothing moves) and ``getAngles("RArm", True)``, from
  a plain ``qi`` client in this process against a stub on the kinematic world;
  interleaved in blocks with ``bare_call_ms_*``, the round trip of a method that
  does nothing on a bare ``qi`` service in a child process of its own, so
  ``<method>_over_bare_ratio`` is the stub's own cost over libqi's; and with
  ``bare_<method>_call_ms_*``, a bare method taking the same arguments and
  giving the same answer, so ``<method>_over_bare_same_args_ratio`` is what the
  stub adds to libqi's marshalling of them;
- ``depth_vga_hz``/``rgb_vga_hz``: distinct frames a second (the image's
  ``sec``/``usec`` changed) through ``getImageRemote``, on the kinematic world
  (the transport's rate) and on the PyBullet door world (``_pybullet``: what a
  client gets); ``bare_buffer_vga_depth_ms_median`` is a VGA depth image's
  worth of raw buffer from the bare service, the transport's floor per frame;
- ``velocity_tracking_error_rad_rms``/``_max``: the ``naoqi://`` backend's
  velocity emulation, a sine of joint velocity on the probe joint through the
  safety layer, the measured angle against the integral over wall time of the
  velocity the safety layer applied;
- ``stop_after_disconnect_ms_median``/``_max``: a client process sends a far,
  slow ``setAngles`` and is SIGKILLed; the time until the joint stopped moving.

Every process started here is stopped here, and ``processes_left`` says none is.
"""

from __future__ import annotations

import argparse
import bisect
import itertools
import math
import os
import platform
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from romeo_sdk.errors import BackendUnavailableError, RomeoError
from romeo_sdk.figures import print_figures, write_figures

from .launch import StubProcess, free_port
from .naoqi_api import K_DEPTH, K_RGB, K_VGA, resolution_size

# call latency: blocks of each method in turn, so the stub and the bare service share the machine's moments
CALL_BLOCKS, CALLS_PER_BLOCK, WARMUP_CALLS = 10, 200, 50
# image rates: at most this many calls a second of --seconds (a bound on the loop, far above what libqi does)
MAX_IMAGE_CALLS_PER_S = 2000
# velocity tracking: v = AMPLITUDE sin(2 pi FREQ t) on PROBE for TRACK_SECONDS, commanded every TICK
PROBE, AMPLITUDE, FREQ, TRACK_SECONDS, TICK = "RElbowYaw", 0.5, 0.5, 4.0, 0.01
# stop after a disconnect: REPEATS kills, each KILL_AFTER into a motion at STOP_FRACTION of the joint's speed
REPEATS, KILL_AFTER, STOP_FRACTION = 5, 0.3, 0.05
POLL = 0.002  # s between two getAngles while waiting for the joint to stop
STILL = 0.03  # s with no change (3 motion cycles of 10 ms): the joint has stopped
STOP_DEADLINE = 2.0  # s after the kill: a joint still moving then has not stopped
# a late motion cycle takes the missed time in one step, and a PyBullet step that long takes nearly as long
# again: after a stall (the world's start, a render) the steps shrink back to one cycle over a few seconds
SETTLE = 3.0
MAX_LAG = 0.15  # s: the longest delay looked for between the applied velocity and the measured angle
READY_TIMEOUT = 30.0  # s for a child process (the bare service, a killed client) to say it is ready
# the targets
TARGET_CALL_MS, TARGET_DEPTH_HZ, TARGET_STOP_MS = 0.5, 30.0, 100.0

BARE_SERVER = r"""
import os, sys
import qi, qi.logging
qi.logging.setLevel(qi.logging.ERROR)
BUF = bytes(int(sys.argv[2]))
class Bare:
    def ping(self):
        return None
    def setAngles(self, names, angles, fraction):  # ALMotion's arguments, doing nothing with them
        return None
    def getAngles(self, names, useSensors):  # and its answer's shape, the arm's 8 angles
        return [0.0] * 8
    @qi.bind("r", ())
    def buffer(self):
        return BUF
s = qi.Session()
s.listenStandalone(sys.argv[1])
s.registerService("Bare", Bare())
print("listening on", sys.argv[1], flush=True)
sys.stdin.read()  # until the bench closes it
os._exit(0)  # libqi's threads abort an ordinary exit
"""

KILLED_CLIENT = r"""
import sys, time
import qi, qi.logging
qi.logging.setLevel(qi.logging.ERROR)
s = qi.Session()
s.connect(sys.argv[1])
s.service("ALMotion").setAngles(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))
print("sent", flush=True)
time.sleep(60)  # SIGKILLed long before
"""


# ------------------------------------------------------------------ processes
def _stat(pid: int) -> tuple[str, int, str] | None:
    """(state, ppid, start time) of a process, or None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    f = text.rsplit(")", 1)[1].split()
    return f[0], int(f[1]), f[19]


def _descendants(pid: int) -> dict[int, str]:
    """Every live process under ``pid`` (children, theirs, ...): pid -> start time (pids are reused)."""
    parent: dict[int, tuple[int, str]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit() and (st := _stat(int(d))) is not None and st[0] != "Z":
            parent[int(d)] = (st[1], st[2])
    out: dict[int, str] = {}
    frontier = [pid]
    while frontier:
        p = frontier.pop()
        for c, (pp, start) in parent.items():
            if pp == p and c not in out:
                out[c] = start
                frontier.append(c)
    return out


class _Child:
    """A ``python -c SCRIPT ARGS`` child whose stdout lines are read without blocking."""

    def __init__(self, script: str, *args: str, stdin: bool = False) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", script, *args], text=True,
                                     stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._pump, args=(self.proc.stdout, self.lines.put), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, self.stderr.append), daemon=True).start()

    @staticmethod
    def _pump(stream: Any, put: Any) -> None:
        for line in stream:
            put(line)

    def wait_line(self, mark: str, timeout: float = READY_TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                if mark in self.lines.get(timeout=min(left, 0.5)):
                    return
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
        raise BackendUnavailableError(f"a benchmark child process did not say '{mark}' "
                                      f"(exit {self.proc.poll()}): {''.join(self.stderr[-5:]).strip()}")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        """Its stdin closed (the bare service then exits), then killed if it does not go."""
        if self.proc.poll() is None and self.proc.stdin is not None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        self.kill()


class _Processes:
    """Every process the bench starts, and theirs: stopped in ``stop_all``, then checked gone."""

    def __init__(self) -> None:
        self.stubs: list[StubProcess] = []
        self.children: list[_Child] = []
        self.seen: dict[int, str] = {}

    def _note(self) -> None:
        self.seen.update(_descendants(os.getpid()))

    def stub(self, world: str) -> StubProcess:
        print(f"[bench] starting romeo naoqi-stub --world {world}", file=sys.stderr)
        s = StubProcess(["--world", world])
        self.stubs.append(s)
        s.start()
        self._note()  # the stub and its world process
        return s

    def bare(self, buffer_bytes: int) -> tuple[_Child, str]:
        url = f"tcp://127.0.0.1:{free_port()}"
        c = self.child(BARE_SERVER, url, str(buffer_bytes), stdin=True)
        c.wait_line("listening on ")
        return c, url

    def child(self, script: str, *args: str, stdin: bool = False) -> _Child:
        c = _Child(script, *args, stdin=stdin)
        self.children.append(c)
        self._note()
        return c

    def stop_stub(self, s: StubProcess) -> None:
        self._note()
        s.stop()

    def stop_all(self) -> None:
        self._note()
        for c in self.children:
            c.stop()
        for s in self.stubs:
            s.stop()

    def left(self, timeout: float = 5.0) -> list[int]:
        """The processes seen that are still running (a stub's world exits when its pipe closes)."""
        deadline = time.monotonic() + timeout
        while True:
            alive = [p for p, start in self.seen.items()
                     if (st := _stat(p)) is not None and st[0] != "Z" and st[2] == start]
            if not alive or time.monotonic() > deadline:
                return alive
            time.sleep(0.1)


# ------------------------------------------------------------- measurements
def _session(url: str) -> Any:
    import qi

    s = qi.Session()
    s.connect(url)
    return s


def _ms(xs: list[float], q: float) -> float:
    return 1000 * float(np.percentile(xs, q))


def _call_latency(stub_url: str, bare_url: str) -> dict[str, float]:
    """setAngles, getAngles and the bare service's ping, interleaved in blocks."""
    stub_s, bare_s = _session(stub_url), _session(bare_url)
    try:
        motion, bare = stub_s.service("ALMotion"), bare_s.service("Bare")
        arm = [n for n in motion.getBodyNames("RArm") if not n.endswith("Hand")]
        held = motion.getAngles(arm, False)  # commanded where they are: setAngles moves nothing
        methods = {
            "bare": bare.ping,
            "setAngles": lambda: motion.setAngles(arm, held, 0.1),
            "getAngles": lambda: motion.getAngles("RArm", True),
            "bare_setAngles": lambda: bare.setAngles(arm, held, 0.1),
            "bare_getAngles": lambda: bare.getAngles("RArm", True),
        }
        times: dict[str, list[float]] = {k: [] for k in methods}
        for fn in methods.values():
            for _ in range(WARMUP_CALLS):
                fn()
        clock = time.perf_counter
        with tqdm(total=CALL_BLOCKS * len(methods) * CALLS_PER_BLOCK, desc="call latency", unit="call",
                  file=sys.stderr, leave=False) as bar:
            for _ in range(CALL_BLOCKS):
                for name, fn in methods.items():
                    ts = times[name]
                    for _ in range(CALLS_PER_BLOCK):
                        t0 = clock()
                        fn()
                        ts.append(clock() - t0)
                    bar.update(CALLS_PER_BLOCK)
    finally:
        stub_s.close()
        bare_s.close()
    out: dict[str, float] = {}
    for name in methods:
        out[f"{name}_call_ms_median"] = _ms(times[name], 50)
        out[f"{name}_call_ms_p99"] = _ms(times[name], 99)
    for name in ("setAngles", "getAngles"):
        out[f"{name}_over_bare_ratio"] = out[f"{name}_call_ms_median"] / out["bare_call_ms_median"]
        # over a bare method with the same arguments and answer: the stub's own cost, libqi's marshalling
        # of them taken out
        out[f"{name}_over_bare_same_args_ratio"] = (out[f"{name}_call_ms_median"]
                                                    / out[f"bare_{name}_call_ms_median"])
    out["calls_per_method"] = CALL_BLOCKS * CALLS_PER_BLOCK
    return out


def _bare_buffer_ms(bare_url: str, nbytes: int, calls: int = 200) -> float:
    """A VGA depth image's worth of raw buffer from the bare service: libqi's floor per frame."""
    s = _session(bare_url)
    try:
        fn = s.service("Bare").buffer
        if len(fn()) != nbytes:
            raise RomeoError("the bare service's buffer came back the wrong size")
        ts = []
        for _ in tqdm(range(calls), desc="bare VGA buffer", file=sys.stderr, leave=False):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
    finally:
        s.close()
    return _ms(ts, 50)


def _image_rates(url: str, seconds: float, suffix: str) -> dict[str, float]:
    """Distinct VGA frames a second through getImageRemote, depth then RGB, ``seconds`` each."""
    from romeo_sdk.profiles.profile import load_profile

    nq = load_profile("romeo").naoqi
    w, h = resolution_size(K_VGA)
    out: dict[str, float] = {}
    s = _session(url)
    try:
        video = s.service("ALVideoDevice")
        for key, cam, cs, layers in (("depth_vga", nq.depth_camera, K_DEPTH, 2), ("rgb_vga", nq.color_camera,
                                                                                  K_RGB, 3)):
            handle = video.subscribeCamera("romeo_bench", cam, K_VGA, cs, 30)
            try:
                stamps, calls, bad = set(), 0, 0
                limit = max(1, int(MAX_IMAGE_CALLS_PER_S * seconds))
                t0 = time.perf_counter()
                end = t0 + seconds
                with tqdm(desc=f"{key}{suffix} frames", unit="call", file=sys.stderr, leave=False) as bar:
                    while time.perf_counter() < end and calls < limit:
                        img = video.getImageRemote(handle)
                        calls += 1
                        bar.update(1)
                        if (img[0], img[1]) != (w, h) or len(img[6]) != w * h * layers:
                            bad += 1
                            continue
                        stamps.add((img[4], img[5]))
                wall = time.perf_counter() - t0
            finally:
                video.unsubscribe(handle)
            if bad:
                raise RomeoError(f"{bad} of {calls} {key} images came back the wrong size")
            out[f"{key}_hz{suffix}"] = len(stamps) / wall
            out[f"{key}_calls_hz{suffix}"] = calls / wall
    finally:
        s.close()
    return out


def _velocity_tracking(uri: str, suffix: str) -> dict[str, float | str]:
    """The naoqi:// backend's velocity emulation: a sine of velocity on PROBE, measured against its integral."""
    from romeo_sdk import open_robot

    with open_robot(uri) as robot:
        arm, clock = robot.right_arm, robot.clock
        i = list(arm.joint_names).index(PROBE)
        v = np.zeros(len(arm.joint_names))
        q0 = float(arm.state().position[i])
        t0 = clock.now()
        # the applied velocity, piecewise constant: from times T[k] on, V[k]; C[k] its integral at T[k]
        T, V, C = [0.0], [0.0], [0.0]
        errors: list[float] = []
        seen: list[float] = []  # the measured angles, to count how often the world's sensor changes
        stamps: list[float] = []
        steps = round(TRACK_SECONDS / TICK)
        try:
            for _ in tqdm(range(2 * steps), desc=f"velocity tracking{suffix}", file=sys.stderr, leave=False):
                t = clock.now() - t0
                if t >= TRACK_SECONDS:
                    break
                st = arm.state()
                ts = st.stamp - t0
                k = max(0, bisect.bisect_right(T, ts) - 1)
                errors.append(float(st.position[i]) - (q0 + C[k] + V[k] * (ts - T[k])))
                seen.append(float(st.position[i]))
                stamps.append(ts)
                v[i] = AMPLITUDE * math.sin(2 * math.pi * FREQ * t)
                tc = clock.now() - t0
                applied = float(arm.command_velocities(v)[i])
                C.append(C[-1] + V[-1] * (tc - T[-1]))
                T.append(tc)
                V.append(applied)
                clock.sleep(TICK)
            wall = clock.now() - t0
        finally:
            arm.stop()
    e = np.abs(np.array(errors))
    lag, rms_lagged = _lag(np.array(stamps), np.array(seen) - q0, T, V, C)
    travel = max(C) - min(C)
    changes = sum(a != b for a, b in itertools.pairwise(seen))
    return {f"velocity_tracking_error_rad_rms{suffix}": float(np.sqrt(np.mean(e ** 2))),
            f"velocity_tracking_error_rad_max{suffix}": float(e.max()),
            f"velocity_tracking_travel_rad{suffix}": float(travel),
            f"velocity_tracking_loop_hz{suffix}": len(errors) / wall,
            f"velocity_tracking_sensor_change_hz{suffix}": changes / wall,
            f"velocity_lag_ms{suffix}": 1000 * lag,
            f"velocity_tracking_error_rad_rms_lag_removed{suffix}": rms_lagged}


def _lag(ts: np.ndarray, q: np.ndarray, T: list[float], V: list[float], C: list[float]) -> tuple[float, float]:
    """The delay (s) that best maps the applied velocity's integral onto the measured angles, and the
    rms error left once delayed by it: what a profile's ``naoqi.command_latency`` should say."""
    T_, V_, C_ = np.array(T), np.array(V), np.array(C)

    def integral(t: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(T_, t, side="right") - 1, 0, len(T_) - 1)
        return C_[k] + V_[k] * np.maximum(0.0, t - T_[k])

    shifts = np.arange(0.0, MAX_LAG + 1e-9, 0.001)
    rms = [float(np.sqrt(np.mean((q - integral(ts - s)) ** 2))) for s in shifts]
    best = int(np.argmin(rms))
    return float(shifts[best]), rms[best]


def _stop_after_disconnect(url: str, procs: _Processes) -> dict[str, float | str]:
    """REPEATS times: a client process sends a far, slow setAngles and is SIGKILLed KILL_AFTER later;
    from this process's own session, the time from the kill until the joint stopped moving."""
    s = _session(url)
    stops, coasts, moving, stopped = [], [], 0, 0
    try:
        motion = s.service("ALMotion")
        lower, upper, vmax, _ = motion.getLimits(PROBE)[0]
        for _ in tqdm(range(REPEATS), desc="stop after disconnect", file=sys.stderr, leave=False):
            q0 = motion.getAngles(PROBE, True)[0]
            target = upper if upper - q0 > q0 - lower else lower
            c = procs.child(KILLED_CLIENT, url, PROBE, repr(float(target)), repr(STOP_FRACTION))
            try:
                c.wait_line("sent")
                time.sleep(KILL_AFTER)
                q_kill = motion.getAngles(PROBE, True)[0]
                t_kill = time.perf_counter()
                c.proc.kill()  # reaped after the watch, so the watch starts at once
                moving += q_kill != q0
                last, t_last = q_kill, t_kill
                while (t := time.perf_counter()) - t_kill < STOP_DEADLINE:
                    q = motion.getAngles(PROBE, True)[0]
                    t = time.perf_counter()
                    if q != last:
                        last, t_last = q, t
                    elif t - t_last >= STILL:
                        stopped += 1
                        break
                    time.sleep(POLL)
                else:
                    t_last = t  # still moving at the deadline: the figure is the deadline
            finally:
                c.kill()
            stops.append(1000 * (t_last - t_kill))
            coasts.append(1000 * abs(last - q_kill))
    finally:
        s.close()
    return {"stop_after_disconnect_ms_median": float(np.median(stops)),
            "stop_after_disconnect_ms_max": float(max(stops)),
            "stop_after_disconnect_coast_mrad_max": float(max(coasts)),
            "stop_after_disconnect_repeats": REPEATS,
            "stop_after_disconnect_moving_at_kill": int(moving),
            "stop_after_disconnect_stopped": int(stopped),
            "stop_after_disconnect_speed_rad_s": float(STOP_FRACTION * vmax)}


# ------------------------------------------------------------------- the run
def _context() -> dict[str, Any]:
    import qi

    return {"cpu_count": os.cpu_count(), "python": platform.python_version(),
            "qi_version": getattr(qi, "__version__", "?"), "loadavg_1min_at_start": os.getloadavg()[0]}


def _targets(out: dict[str, Any]) -> list[tuple[str, float, str, bool]]:
    rows = [(f"{m}_call_ms_median", out[f"{m}_call_ms_median"], f"<= {TARGET_CALL_MS}",
             out[f"{m}_call_ms_median"] <= TARGET_CALL_MS) for m in ("setAngles", "getAngles")]
    rows.append(("depth_vga_hz (kinematic)", out["depth_vga_hz"], f">= {TARGET_DEPTH_HZ:g}",
                 out["depth_vga_hz"] >= TARGET_DEPTH_HZ))
    for k in ("stop_after_disconnect_ms_median", "stop_after_disconnect_ms_max"):
        met = out[k] <= TARGET_STOP_MS and out["stop_after_disconnect_stopped"] == REPEATS
        rows.append((k, out[k], f"<= {TARGET_STOP_MS:g}", met))
    return rows


def run_bench(args: argparse.Namespace) -> int:
    """The kinematic stub (calls, images, velocity, stop), then the PyBullet stub (images, velocity)."""
    from . import quiet_qi

    seconds = float(args.seconds)
    if not 0 < seconds <= 30:
        raise RomeoError(f"--seconds is how long each rate is measured, 0 to 30 s; got {args.seconds}")
    quiet_qi()
    w0 = time.perf_counter()
    out: dict[str, Any] = {}
    context = _context()
    procs = _Processes()
    try:
        vga_depth_bytes = 2 * math.prod(resolution_size(K_VGA))
        bare, bare_url = procs.bare(vga_depth_bytes)
        stub = procs.stub("kinematic")
        out.update(_call_latency(stub.url, bare_url))
        out.update(_image_rates(stub.url, seconds, ""))
        out["bare_buffer_vga_depth_ms_median"] = _bare_buffer_ms(bare_url, vga_depth_bytes)
        out["bare_buffer_vga_depth_hz"] = 1000 / out["bare_buffer_vga_depth_ms_median"]
        bare.stop()
        out.update(_velocity_tracking(stub.uri, ""))
        out.update(_stop_after_disconnect(stub.url, procs))
        procs.stop_stub(stub)
        pb = procs.stub("pybullet")
        time.sleep(SETTLE)  # velocity first: a VGA render holds the world for its duration (see SETTLE)
        out.update(_velocity_tracking(pb.uri, "_pybullet"))
        out.update(_image_rates(pb.url, seconds, "_pybullet"))
    finally:
        procs.stop_all()
    left = procs.left()
    out["processes_started"] = len(procs.seen)
    out["processes_left"] = len(left)
    out["bench_seconds"] = time.perf_counter() - w0
    out.update(context)
    out["note"] = ("loopback; call_ms: setAngles of the 7 RArm joints at their command, getAngles('RArm', True), "
                   "bare = a do-nothing method of a bare qi service (libqi's floor), interleaved in blocks; "
                   "*_hz: distinct frames (sec/usec changed) a second through getImageRemote, *_calls_hz every "
                   f"answer; velocity tracking: {AMPLITUDE} rad/s sine at {FREQ} Hz on {PROBE} for "
                   f"{TRACK_SECONDS:g} s through the naoqi:// backend, measured angle against the integral of "
                   "the applied velocity over wall time; stop_after_disconnect: a client process's slow far "
                   f"setAngles, SIGKILLed {KILL_AFTER} s in, until the joint no longer changes for "
                   f"{1000 * STILL:.0f} ms")
    targets = _targets(out)
    for name, _, _, met in targets:
        out[f"target_met_{name.split(' ')[0]}"] = met
    print_figures(out)
    print("targets (the issue's):")
    for name, value, target, met in targets:
        print(f"  {name:<34} {value:8.3f}   [target {target}]  {'met' if met else 'NOT met'}")
    if left:
        print(f"processes still running after the bench: {left}", file=sys.stderr)
    if args.json:
        write_figures(args.json, out, indent=2)
    return 0 if not left else 1
