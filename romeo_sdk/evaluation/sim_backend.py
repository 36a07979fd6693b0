"""The simulator URI an evaluation runs every job on, checked once before the first job.

Evaluations judge what the robot did or saw against the simulator's ground
truth, so they run on the default simulator or on it with options (another
render path, say). A wrong URI, or a renderer this machine cannot load, is
said at once, not by every worker after the first job.
"""

from __future__ import annotations

from romeo_sdk.errors import RomeoError

SIMULATOR = "pybullet"  # the installed simulator whose ground truth the evaluations read


def simulator_uri(uri: str | None, judged: str) -> str:
    """``uri`` (default: the simulator) if it names the simulator, opened once; ``judged`` says what the
    evaluation judges, for the error ("the door evaluation judges doors")."""
    uri = uri or SIMULATOR
    if uri.partition("?")[0] != SIMULATOR:
        raise RomeoError(f"--backend {uri!r}: {judged} from the simulator's ground truth, so it runs on "
                         f"{SIMULATOR} (with options, e.g. {SIMULATOR}?renderer=egl)")
    if uri != SIMULATOR:
        from romeo_sdk.registry import open_robot

        with open_robot(uri, seed=0):
            pass
    return uri
