"""Silencing what C libraries print straight to file descriptor 1.

PyBullet prints "argv[0]=" on connect, PlaCo lists the link pairs that touch in
the neutral pose, OSQP reports on polishing: none of it is for the user, and it
lands between a CLI's progress bars and its results. Python output is unaffected.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def quiet_stdout(enabled: bool = True, stderr: bool = False) -> Iterator[None]:
    """Send fd 1 (and fd 2 with ``stderr``) to /dev/null for the block."""
    if not enabled:
        yield
        return
    streams = [sys.stdout] + ([sys.stderr] if stderr else [])
    fds = []
    for s in streams:
        s.flush()
        try:
            fds.append(s.fileno())
        except (AttributeError, OSError, ValueError):  # no real stream (captured, redirected)
            pass
    saved = [os.dup(fd) for fd in fds]
    try:
        with open(os.devnull, "w") as null:
            for fd in fds:
                os.dup2(null.fileno(), fd)
            yield
    finally:
        for fd, sv in zip(fds, saved, strict=True):
            os.dup2(sv, fd)
            os.close(sv)
