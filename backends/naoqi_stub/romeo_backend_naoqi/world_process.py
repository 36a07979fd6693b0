"""A world in a process of its own, as the simulator SDK's simulator ran beside ``naoqi-bin``.

A physics engine called from Python holds the interpreter lock while it
steps: in the stub's process, every client call would wait for the physics
(measured: 4.7 ms median per call with the PyBullet world in-process, against
1.7 ms with the kinematic world). Behind this proxy the world steps in a child
process, one pipe round trip per motion cycle, and the stub's own process
is left to answer clients.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from romeo_sdk.errors import BackendUnavailableError, RomeoError

from .world import World

STARTUP_TIMEOUT = 120.0  # s for the child to build its world (a first PyBullet load can take a while)


def _serve(factory: Callable[[], World], conn: Any) -> None:
    """The child: build the world, then answer requests until told to close or the parent goes away."""
    try:
        world = factory()
        world.start()
    except Exception as e:  # the parent re-raises it with its message
        conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ready", world.joints))
    try:
        while True:
            try:
                op, args = conn.recv()
            except EOFError:  # the stub died: so does its world
                return
            if op == "close":
                conn.send(("ok", None))
                return
            try:
                conn.send(("ok", getattr(world, op)(*args)))
            except Exception as e:
                conn.send(("error", f"{type(e).__name__}: {e}"))
    finally:
        world.close()


class WorldProcess(World):
    """``factory()`` (picklable; builds the world) run in a spawned child; the ``World`` calls relayed."""

    def __init__(self, factory: Callable[[], World]) -> None:
        self._factory = factory
        self._conn: Any = None
        self._proc: Any = None
        self.joints = {}

    def start(self) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(self._factory, child), name="naoqi-stub-world", daemon=True)
        self._proc.start()
        child.close()
        if not self._conn.poll(STARTUP_TIMEOUT):
            self.close()
            raise BackendUnavailableError(f"the stub's world did not start within {STARTUP_TIMEOUT:.0f} s")
        kind, payload = self._conn.recv()
        if kind != "ready":
            self.close()
            raise BackendUnavailableError(f"the stub's world failed to start: {payload}")
        self.joints = payload

    def _ask(self, op: str, *args: Any) -> Any:
        try:
            self._conn.send((op, args))
            kind, payload = self._conn.recv()
        except (EOFError, OSError, BrokenPipeError):
            raise RomeoError("the stub's world process died; restart romeo naoqi-stub") from None
        if kind == "error":
            raise RomeoError(f"the stub's world: {payload}")
        return payload

    def close(self) -> None:
        if self._proc is None:
            return
        try:
            if self._proc.is_alive():
                self._ask("close")
        except RomeoError:
            pass
        self._proc.join(timeout=10)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        self._conn.close()
        self._proc = None

    def read_sensors(self) -> dict[str, float]:
        return self._ask("read_sensors")

    def write_actuators(self, values: Mapping[str, float], dt: float) -> None:
        self._ask("write_actuators", dict(values), dt)

    def advance(self, dt: float) -> None:
        self._ask("advance", dt)

    def cycle(self, values: Mapping[str, float], dt: float) -> dict[str, float]:
        return self._ask("cycle", dict(values), dt)

    def image(self, camera: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        return self._ask("image", camera, width, height)

    def ground_truth(self) -> dict[str, float]:
        return self._ask("ground_truth")
