"""The ``naoqi://`` backend: the backend contract over the NAOqi protocol, against ``romeo naoqi-stub``.

The stub runs the kinematic world, whose camera faces a wall at 1.2 m (so the
contract's "most pixels have depth" holds everywhere). It is a real-time robot
reached over loopback: the contract's time tolerances follow
``robot.hardware.clock_step`` (None here, a wall clock). Then what only a
networked robot can do: be absent when opened, die while in use. Nothing may
be left behind: no stub process, nothing still holding its port.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from romeo_backend_naoqi.launch import StubProcess, free_port
from romeo_backend_naoqi.server import WATCH_PERIOD

from romeo_sdk import open_robot
from romeo_sdk.errors import BackendUnavailableError, ConnectionLostError
from romeo_sdk.robot import Robot
from romeo_sdk.testing.contract import *  # noqa: F403 (the contract's tests, run here on naoqi://)
from romeo_sdk.testing.contract import feed
from tests.naoqi_support import assert_nothing_left

pytestmark = pytest.mark.xdist_group("naoqi_backend")  # one worker, so one stub for the contract


OPEN_STATES = {"01", "08"}  # ESTABLISHED, CLOSE_WAIT: a connection the server still holds a socket for


def server_connections(port: int) -> int:
    """How many client connections the server listening on ``port`` still holds open (the kernel's view)."""
    count = 0
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            f = row.split()
            if len(f) > 3 and f[3] in OPEN_STATES and int(f[1].rsplit(":", 1)[1], 16) == port:
                count += 1
    return count


def wait_disconnect_seen(port: int, keep: int) -> None:
    """Until the stub holds no more than ``keep`` connections, then long enough for its watch to look."""
    deadline = time.monotonic() + 5.0
    while server_connections(port) > keep and time.monotonic() < deadline:
        time.sleep(0.005)
    assert server_connections(port) <= keep, "the stub did not close a closed client's connection"
    time.sleep(3 * WATCH_PERIOD)




@pytest.fixture(scope="module")
def start_pose(stub: StubProcess) -> Iterator[tuple[Any, list[float]]]:
    """A session of the test's own (held for the module) and every joint's angle as the stub started."""
    import qi

    s = qi.Session()
    s.connect(stub.url)
    motion = s.service("ALMotion")
    yield motion, list(motion.getAngles("Body", True))
    s.close()


@pytest.fixture
def robot(stub: StubProcess, start_pose: tuple[Any, list[float]]) -> Iterator[Robot]:
    """A fresh robot per test, as the contract gets on the other backends: back in the stub's start pose,
    on a connection of its own.

    The stub stops all motion when it sees any client go (the protocol names no caller), so the next
    test starts only once the stub has seen this one's connection close: otherwise that stop could land
    on the next test's first commands.
    """
    motion, pose = start_pose
    motion.angleInterpolationWithSpeed("Body", pose, 1.0)  # blocking: back where every test starts
    held = server_connections(stub.port)
    with open_robot(stub.uri) as r:
        yield r
    wait_disconnect_seen(stub.port, keep=held)


# ----------------------------------------------------------- absent / dying
def test_no_robot_listening_is_backend_unavailable_naming_the_stub() -> None:
    port = free_port()
    t0 = time.monotonic()
    with pytest.raises(BackendUnavailableError, match="romeo naoqi-stub") as e:
        with open_robot(f"naoqi://127.0.0.1:{port}"):
            pytest.fail("connected to a port nothing listens on")
    assert str(port) in str(e.value)  # the message says where it looked
    assert time.monotonic() - t0 < 10.0


def test_a_killed_stub_is_connection_lost_and_the_exit_does_not_hang() -> None:
    """A robot process that crashes mid-use: every next command or read is a ``ConnectionLostError``
    (what an app catches), never libqi's bare ``RuntimeError``, and leaving the ``with`` block returns."""
    stub = StubProcess(("--world", "kinematic")).start()
    outcome: dict[str, object] = {}

    def use_then_lose() -> None:
        try:
            with open_robot(stub.uri) as r:
                arm = r.right_arm
                v = np.zeros(len(arm.joint_names))
                v[3] = 0.3
                feed(arm, r.clock, v, 0.1)
                outcome["moved"] = True
                stub.kill()
                # past one robot cycle: within it a read is the cycle's reading (sensors change no faster), and a
                # command equal to the one held sends nothing, so neither would meet the dead link yet
                time.sleep(3 * r.profile.naoqi.cycle)
                calls = {
                    "command": lambda: arm.command_velocities(v),
                    "read": arm.positions,
                    "stop": arm.stop,
                    "camera": r.camera.read,
                    "head": lambda: r.head.set_targets(np.zeros(len(r.head.joint_names))),
                    "hand": lambda: r.gripper(r.profile.hand_of(arm.name)).set_aperture(0.5),
                    "sleep": lambda: r.clock.sleep(0.05),
                }
                for name, call in calls.items():
                    try:
                        call()
                        outcome[name] = None
                    except Exception as exc:  # recorded, asserted on in the test's thread
                        outcome[name] = exc
                outcome["hardware"] = r.hardware
                outcome["exit_started"] = time.monotonic()
        except Exception as exc:
            outcome["exit"] = exc
        outcome["exit_ended"] = time.monotonic()

    worker = threading.Thread(target=use_then_lose, daemon=True)
    try:
        worker.start()
        worker.join(timeout=30)
        assert not worker.is_alive(), f"hung: {sorted(outcome)}"
    finally:
        stub.kill()
    assert outcome.get("moved"), outcome
    for name in ("command", "read", "stop", "camera", "head", "hand", "sleep"):
        assert isinstance(outcome[name], ConnectionLostError), (name, outcome[name])
    assert outcome["exit_ended"] - outcome["exit_started"] < 2.0
    # leaving may report the lost connection again (it could not stop the arm), as nothing rawer
    assert outcome.get("exit") is None or isinstance(outcome["exit"], ConnectionLostError), outcome["exit"]
    assert outcome["hardware"].session is None  # the session was released all the same
    assert_nothing_left(stub)
