"""SIGTERM and repeated Ctrl-C stop a command the way one Ctrl-C does.

Python turns the first SIGINT into ``KeyboardInterrupt``, and the ``with
open_robot(...)`` block then stops every arm and closes the recording with its
footer. Two things broke that: SIGTERM (a supervisor, ``kill``, a CI timeout)
ended the process on the spot, with the last velocity held and the recording
cut; and a second Ctrl-C, a few milliseconds after the first, interrupted that
very clean-up. Here the first of either signal raises ``Interrupted`` (a
``KeyboardInterrupt``), and the ones that follow while the command unwinds are
reported and ignored, so the stop commands and the footer are written. The
fourth one gives up on the clean-up, for a user who really means it.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

HANDLED = (signal.SIGINT, signal.SIGTERM)
GIVE_UP_AFTER = 3  # signals ignored while stopping before the process exits without its clean-up


class Interrupted(KeyboardInterrupt):
    """The command was stopped by a signal; ``exit_code`` is the shell's 128 + its number."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.name = signal.Signals(signum).name
        super().__init__(self.name)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """While the block runs, the first SIGINT or SIGTERM raises ``Interrupted``; later ones are ignored.

    A block that ends without a signal puts the previous handlers back.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set handlers; a caller's own thread keeps Python's defaults
        return
    state = {"first": 0, "ignored": 0}

    def handler(signum: int, frame: object) -> None:
        if not state["first"]:
            state["first"] = signum
            raise Interrupted(signum)
        state["ignored"] += 1
        if state["ignored"] > GIVE_UP_AFTER:
            print("romeo: giving up on the stop; the recording may lack its footer", file=sys.stderr)
            os._exit(128 + signum)
        print(f"romeo: {signal.Signals(signum).name}: still stopping the robot and closing the recording "
              f"(signal {GIVE_UP_AFTER + 1 - state['ignored']} more times to give up)", file=sys.stderr)

    previous = {s: signal.signal(s, handler) for s in HANDLED}
    try:
        yield
    finally:
        if not state["first"]:
            for s, h in previous.items():
                signal.signal(s, h)
        else:
            # the process is on its way out, its clean-up done: a late signal must not end it by SIGINT as if
            # the stop had not happened. Ignored rather than handled, because Python puts the default action
            # back for a handler of its own as it shuts down (not for an ignored signal)
            for s in HANDLED:
                signal.signal(s, signal.SIG_IGN)


__all__ = ["Interrupted", "stop_on_signals"]
