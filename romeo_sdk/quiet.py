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
def quiet_stdout(enabled: bool = True) -> Iterator[None]:
    if not enabled:
        yield
        return
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (captured, redirected)
        yield
        return
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
