"""What the NAOqi tests share: the profile and model they check against, and one stub on the kinematic world.

``tests/conftest.py`` loads this module as a plugin, so every test module can
ask for these fixtures; the stub is module-scoped (one per module that asks),
and it also proves nothing is left behind once it stops, its world process
included.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from romeo_backend_naoqi.launch import StubProcess

from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile, load_profile


@pytest.fixture(scope="module")
def profile() -> RobotProfile:
    return load_profile("romeo")


@pytest.fixture(scope="module")
def model(profile: RobotProfile) -> KinematicModel:
    return KinematicModel(profile)


def processes_mentioning(port: int) -> list[int]:
    """Pids (other than ours) whose command line names ``port`` on loopback: a stub, or its world process."""
    mark = f"127.0.0.1:{port}".encode()
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if any(arg.endswith(mark) for arg in (d / "cmdline").read_bytes().split(b"\0")):
                found.append(int(d.name))
        except OSError:  # gone meanwhile, or not ours to read
            continue
    return found


def assert_nothing_left(stub: StubProcess) -> None:
    assert stub.proc is not None and stub.proc.poll() is not None, "the stub process is still running"
    deadline = time.monotonic() + 5.0
    left = processes_mentioning(stub.port)
    while left and time.monotonic() < deadline:  # a child may take a moment to see its parent go
        time.sleep(0.05)
        left = processes_mentioning(stub.port)
    assert not left, f"processes still mention port {stub.port}: {left}"


@pytest.fixture(scope="module")
def stub() -> Iterator[StubProcess]:
    """``romeo naoqi-stub --world kinematic`` on a free loopback port, stopped by SIGINT after the module."""
    s = StubProcess(("--world", "kinematic")).start()
    try:
        yield s
    finally:
        code = s.stop()
    assert code == 0, "".join(s.stderr)  # SIGINT is a clean stop
    assert_nothing_left(s)
