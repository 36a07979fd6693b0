"""A world in a process of its own, stepping on its own clock, as the simulator SDK's simulator ran
beside ``naoqi-bin``.

A physics engine called from Python holds the interpreter lock while it
steps: in the stub's process, every client call would wait for the physics
(measured: 4.7 ms median per call with the PyBullet world in-process, against
1.7 ms with the kinematic world). And a world stepped in lock-step from the
stub's cycle makes that cycle wait for the physics too: on two busy cores a
10 ms cycle then took 9 ms median, 30 ms at the 90th percentile, and fell
into catching up in 70 ms lumps.

So the child runs a real-time loop of its own, in whole physics steps of wall
time: it applies the newest actuator values the stub sent (a robot's DCM
takes the newest setpoints each cycle, whenever they came), and after each
step sends back its sensors; the stub's cycle only posts setpoints and reads
the newest sensors, waiting for nothing. Setpoints that stop coming (a stub
stuck for ``HOLD_AFTER``) leave the joints held where they are, not moving.
Images and ground truth are asked for and answered between two steps.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from romeo_sdk.errors import BackendUnavailableError, RomeoError

from .world import World

STARTUP_TIMEOUT = 120.0  # s for the child to build its world (a first PyBullet load can take a while)
ANSWER_TIMEOUT = 30.0  # s a question to the world may take (a 4VGA render on a loaded machine)
HOLD_AFTER = 0.05  # s without setpoints after which the child holds every joint still
MAX_LUMP = 0.05  # s of world time one loop may step at most (behind more, the world falls behind wall time)


def _serve(factory: Callable[[], World], conn: Any, step: float) -> None:
    """The child: build the world, then step it in real time until told to close or the parent goes away."""
    try:
        world = factory()
        world.start()
    except Exception as e:  # the parent re-raises it with its message
        conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ready", world.joints))
    try:
        _loop(world, conn, step)
    finally:
        world.close()


def _loop(world: World, conn: Any, step: float) -> None:
    """Whole physics steps of wall time; the setpoints ramp from the last ones to the newest over the
    stub's cycle, so a joint moves at the setpoints' rate, not in a jump per packet."""
    last_step = last_cmd = time.monotonic()
    ramp = _Ramp()
    held = False
    while True:
        wait = max(0.0, last_step + step - time.monotonic())
        try:
            ready = conn.poll(wait)
            while ready:
                op, args = conn.recv()
                if op == "close":
                    conn.send(("answer", None))
                    return
                if op == "actuate":
                    last_cmd, held = time.monotonic(), False
                    ramp.retarget(args[0], args[1], last_cmd)
                else:
                    try:
                        conn.send(("answer", getattr(world, op)(*args)))
                    except Exception as e:
                        conn.send(("error", f"{type(e).__name__}: {e}"))
                ready = conn.poll(0)
        except (EOFError, OSError):  # the stub died: so does its world
            return
        now = time.monotonic()
        n = int((now - last_step) / step)
        if n == 0:
            continue
        dt = min(n * step, MAX_LUMP)
        last_step = now if n * step > MAX_LUMP else last_step + n * step
        if now - last_cmd > HOLD_AFTER and not held:  # the stub went quiet: hold, do not coast
            ramp.hold(world.read_sensors(), now)
            held = True
        world.write_actuators(ramp.at(now), dt)
        world.advance(dt)
        try:
            conn.send(("sensors", world.read_sensors()))
        except (EOFError, OSError):
            return


class _Ramp:
    """Setpoints that go from where they were to the newest over one period of the stub's cycle."""

    def __init__(self) -> None:
        self.start: dict[str, float] = {}
        self.goal: dict[str, float] = {}
        self.t0, self.period = 0.0, 1.0

    def retarget(self, goal: Mapping[str, float], period: float, now: float) -> None:
        here = self.at(now)
        self.start = {n: here.get(n, v) for n, v in goal.items()}
        self.goal, self.t0, self.period = dict(goal), now, max(period, 1e-3)

    def hold(self, sensors: Mapping[str, float], now: float) -> None:
        self.start = self.goal = {n: sensors[n] for n in self.goal}
        self.t0 = now

    def at(self, now: float) -> dict[str, float]:
        a = min(1.0, (now - self.t0) / self.period)
        return {n: self.start[n] + a * (g - self.start[n]) for n, g in self.goal.items()}


class WorldProcess(World):
    """``factory()`` (picklable; builds the world) run in a spawned child on its own real-time loop."""

    thread_safe = True  # setpoints are posted, questions queue on their own lock

    def __init__(self, factory: Callable[[], World], step: float = 0.005) -> None:
        self._factory = factory
        self._step = step
        self._conn: Any = None
        self._proc: Any = None
        self._answers: queue.Queue[tuple[str, Any]] = queue.Queue()
        self._sensors: dict[str, float] = {}
        self._send_lock = threading.Lock()
        self._ask_lock = threading.Lock()
        self.joints = {}

    def start(self) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(self._factory, child, self._step),
                                 name="naoqi-stub-world", daemon=True)
        self._proc.start()
        child.close()
        try:
            if not self._conn.poll(STARTUP_TIMEOUT):
                raise BackendUnavailableError(f"the stub's world did not start within {STARTUP_TIMEOUT:.0f} s")
            kind, payload = self._conn.recv()
        except (EOFError, OSError):
            kind, payload = "error", "its process exited (see the messages above)"
        if kind != "ready":
            self.close()
            raise BackendUnavailableError(f"the stub's world failed to start: {payload}")
        self.joints = payload
        self._sensors = self._ask_now("read_sensors")
        threading.Thread(target=self._read, name="naoqi-stub-world-reader", daemon=True).start()

    def _ask_now(self, op: str, *args: Any) -> Any:
        """A question before the reader thread runs (startup)."""
        self._conn.send((op, args))
        while True:
            kind, payload = self._conn.recv()
            if kind != "sensors":
                return payload

    def _read(self) -> None:
        """Sorts what the child sends: sensors (the newest kept), answers (queued for the asker)."""
        while True:
            try:
                kind, payload = self._conn.recv()
            except (EOFError, OSError):
                self._answers.put(("error", "the stub's world process died; restart romeo naoqi-stub"))
                return
            if kind == "sensors":
                self._sensors = payload
            else:
                self._answers.put((kind, payload))

    def _send(self, msg: tuple[str, Any]) -> None:
        try:
            with self._send_lock:
                self._conn.send(msg)
        except (EOFError, OSError, BrokenPipeError):
            raise RomeoError("the stub's world process died; restart romeo naoqi-stub") from None

    def _ask(self, op: str, *args: Any) -> Any:
        with self._ask_lock:
            self._send((op, args))
            try:
                kind, payload = self._answers.get(timeout=ANSWER_TIMEOUT)
            except queue.Empty:
                raise RomeoError(f"the stub's world did not answer {op} within {ANSWER_TIMEOUT:.0f} s") from None
        if kind == "error":
            raise RomeoError(f"the stub's world: {payload}")
        return payload

    def close(self) -> None:
        if self._proc is None:
            return
        try:
            if self._proc.is_alive():
                self._send(("close", ()))
        except RomeoError:
            pass
        self._proc.join(timeout=10)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        self._conn.close()
        self._proc = None

    def read_sensors(self) -> dict[str, float]:
        return dict(self._sensors)

    def write_actuators(self, values: Mapping[str, float], dt: float) -> None:
        self._send(("actuate", (dict(values), dt)))

    def advance(self, dt: float) -> None:
        """The child keeps its own time: nothing to do."""

    def cycle(self, values: Mapping[str, float], dt: float) -> dict[str, float]:
        self.write_actuators(values, dt)
        return self.read_sensors()

    def image(self, camera: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        return self._ask("image", camera, width, height)

    def ground_truth(self, name: str) -> object:
        return self._ask("ground_truth", name)
