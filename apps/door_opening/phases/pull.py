"""pull: tug, let the lever back, and swing the held door along its arc (``skills.swing``).

Done at ``open_angle`` as the panel confirms it, or at the end of the arm's
reach where that is ``open_enough``. A door that does not move after the tug
is turned again (once, if the lever did not turn all the way), else it is
still latched or locked.
"""

from __future__ import annotations

from ..context import DoorContext
from ..machine import Outcome, Phase
from ..skills import swing


class Pull(Phase):
    name = "pull"

    def execute(self, ctx: DoorContext) -> Outcome:
        return Outcome(swing.swing(ctx, ctx.cfg.pull.open_angle, opening=True))
