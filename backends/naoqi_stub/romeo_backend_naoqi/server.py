"""The NAOqi stub: a libqi service directory serving ALMotion, ALVideoDevice, ALMemory and ALRobotPosture
over a ``World``, with the motion cycle in real time and the robot's side of safety.

Safety here does not trust the client: every target is clipped to the joint's
limits and every speed to its velocity limit (``MotionLayer``), and a client
whose connection closes has the motion in progress stopped within one watch
period (a socket of the stub's closing, ``connections.py``). The protocol gives
a service no caller identity, so a disconnect stops every joint's motion, not
only the lost client's: the next command of a client still connected starts
it again.
"""

from __future__ import annotations

import sys
import threading
import time
from urllib.parse import urlparse

from romeo_sdk.errors import CommandError
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile

from .connections import open_sockets
from .motion import MotionLayer
from .world import World

WATCH_PERIOD = 0.02  # s between looks at the stub's sockets
MAX_CATCH_UP = 50  # cycles the motion thread may run late (a frame's render) before world time falls behind
LOOPBACK = ("127.0.0.1", "::1", "localhost")


def parse_listen(url: str) -> tuple[str, int]:
    """``tcp://HOST:PORT`` -> (host, port), refusing anything libqi would not bind as asked."""
    u = urlparse(url)
    if u.scheme != "tcp" or not u.hostname or u.port is None:
        raise CommandError(f"--listen takes tcp://HOST:PORT (e.g. tcp://127.0.0.1:9559), got {url!r}")
    return u.hostname, u.port


class StubServer:
    """``start()`` listens and runs; ``url`` is where clients connect; ``stop()`` ends both threads."""

    def __init__(self, world: World, profile: RobotProfile, model: KinematicModel,
                 listen: str = "tcp://127.0.0.1:9559") -> None:
        self.host, self.port = parse_listen(listen)
        self.listen = listen
        self.world, self.profile, self.model = world, profile, model
        self.motion = MotionLayer(world, profile.naoqi)
        self.session = None
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self.url = ""
        self.disconnects = 0  # clients seen going away (each stopped the motion in progress)
        self.late_cycles = 0  # cycles the world could not keep up with wall time

    def start(self) -> StubServer:
        import qi

        from .almemory import ALMemory
        from .almotion import ALMotion
        from .alposture import ALRobotPosture
        from .alvideo import ALVideoDevice
        from .stub_world import SERVICE, RomeoStubWorld

        if self.host not in LOOPBACK:
            print(f"naoqi-stub: listening on {self.host}, not loopback: any host that reaches this one can "
                  "move the robot", file=sys.stderr)
        self.motion.start()
        self.memory = ALMemory()
        self.almotion = ALMotion(self.motion, self.profile, self.model)
        services = {
            "ALMotion": self.almotion,
            "ALMemory": self.memory,
            "ALVideoDevice": ALVideoDevice(self.motion, self.profile),
            "ALRobotPosture": ALRobotPosture(self.motion, self.almotion, self.profile),
            SERVICE: RomeoStubWorld(self.motion),  # not NAOqi's: an evaluator's view of the world
        }
        self.motion.on_cycle.append(lambda: self.memory.update_joints(self.motion.sensors, self.motion.actuators))
        self.memory.update_joints(self.motion.sensors, self.motion.actuators)
        self.session = qi.Session()
        try:
            self.session.listenStandalone(self.listen)
        except RuntimeError as e:
            raise CommandError(f"cannot listen on {self.listen}: {str(e).splitlines()[0]}; is another stub "
                               "or robot on that port? choose another with --listen") from None
        for name, obj in services.items():
            self.session.registerService(name, obj)
        self.url = next((e for e in self.session.endpoints() if e.startswith("tcp")), self.listen)
        for fn, name in ((self._cycle_loop, "naoqi-stub-motion"), (self._watch_loop, "naoqi-stub-watch")):
            t = threading.Thread(target=fn, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def _cycle_loop(self) -> None:
        """One motion cycle per period of wall time; a late cycle takes the missed time in one step."""
        period = self.motion.cycle
        nxt = time.monotonic() + period
        while not self._stop.is_set():
            delay = nxt - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            late = int((time.monotonic() - nxt) / period)
            if late > MAX_CATCH_UP:  # the world is slower than real time: its time falls behind
                self.late_cycles += late - MAX_CATCH_UP
                nxt = time.monotonic()
                late = MAX_CATCH_UP
            n = 1 + max(0, late)
            self.motion.step(n * period)
            nxt += n * period

    def _watch_loop(self) -> None:
        """A socket of the stub's that closes is a client's connection ending: its motion stops."""
        known = open_sockets()
        while not self._stop.wait(WATCH_PERIOD):
            now = open_sockets()
            if known - now:
                self.disconnects += len(known - now)
                self.motion.stop()
            known = now

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=5)
        if self.session is not None:
            self.session.close()
            self.session = None
        with self.motion.world_lock:
            self.world.close()

    def __enter__(self) -> StubServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
