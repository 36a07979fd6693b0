"""A ``romeo naoqi-stub`` in a child process on a free loopback port: for tests, benchmarks and evaluations.

It is started as a user starts it (the command line, its ready line read
back), and stopped as a user stops it (SIGINT), then killed if it does not
go: nothing is left behind, the stub's world process included (it exits when
its pipe to the stub closes).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from types import TracebackType

from romeo_sdk.errors import BackendUnavailableError

READY_MARK = "listening on "
START_TIMEOUT = 120.0  # s: a first PyBullet world loads meshes


def _die_with_parent() -> None:
    """In the child, before it runs: SIGTERM when the process that started it dies, however it dies
    (an evaluation's worker killed mid-episode must not leave its stub serving)."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class StubProcess:
    """``with StubProcess(["--world", "kinematic"]) as stub: open_robot(stub.uri)``."""

    def __init__(self, args: Sequence[str] = ("--world", "kinematic"), port: int | None = None,
                 timeout: float = START_TIMEOUT) -> None:
        self.port = port or free_port()
        self.url = f"tcp://127.0.0.1:{self.port}"
        self.uri = f"naoqi://127.0.0.1:{self.port}"
        self.args = [*args, "--listen", self.url]
        self.timeout = timeout
        self.proc: subprocess.Popen[str] | None = None
        self.stderr: list[str] = []

    def start(self) -> StubProcess:
        cmd = [sys.executable, "-m", "romeo_sdk.cli.main", "naoqi-stub", *self.args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=_die_with_parent)
        threading.Thread(target=self._drain_stderr, daemon=True).start()
        deadline = time.monotonic() + self.timeout
        assert self.proc.stdout is not None
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:  # exited before it was ready
                self.proc.wait(timeout=10)
                raise BackendUnavailableError(f"romeo naoqi-stub exited ({self.proc.returncode}) before it was "
                                              f"ready: {''.join(self.stderr[-5:]).strip()}")
            if READY_MARK in line:
                threading.Thread(target=self.proc.stdout.read, daemon=True).start()
                return self
        self.stop()
        raise BackendUnavailableError(f"romeo naoqi-stub was not ready within {self.timeout:.0f} s")

    def _drain_stderr(self) -> None:
        assert self.proc is not None and self.proc.stderr is not None
        for line in self.proc.stderr:
            self.stderr.append(line)

    def kill(self) -> None:
        """SIGKILL: the stub dies as a crashed robot process would (its world follows it)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)

    def stop(self, timeout: float = 15.0) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        return self.proc.returncode

    def __enter__(self) -> StubProcess:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()
