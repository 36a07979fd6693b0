"""``RomeoStubWorld``: what an evaluator may read of the stub's simulated world. Not a NAOqi service.

A real robot has nothing like it, so the ``naoqi://`` backend never calls it;
``romeo eval door --backend naoqi`` judges each door through it. It answers
only the named ground-truth questions below, and evaluates nothing it is sent.
"""

from __future__ import annotations

import qi

from romeo_sdk.errors import CommandError

from .motion import MotionLayer

QUESTIONS = ("hinge_angle", "handle_angle", "latched", "grasped", "self_collisions", "T_base_handle",
             "T_world_base")
SERVICE = "RomeoStubWorld"


@qi.multiThreaded()
class RomeoStubWorld:
    def __init__(self, motion: MotionLayer) -> None:
        self._m = motion

    def groundTruth(self, question) -> object:
        if question not in QUESTIONS:
            raise CommandError(f"{SERVICE}.groundTruth answers {', '.join(QUESTIONS)}; not {question!r}")
        with self._m.world_access():
            return self._m.world.ground_truth(question)

    def worldTime(self) -> float:
        """Seconds of world time since the stub started (behind wall time where the world ran late)."""
        return float(self._m.time)
