"""look: the head to the arm's look posture. Done when the head is within ``head_tolerance`` of it."""

from __future__ import annotations

from ..context import DoorContext
from ..machine import Outcome, Phase
from ..skills import sense


class Look(Phase):
    name = "look"

    def execute(self, ctx: DoorContext) -> Outcome:
        return Outcome(sense.look(ctx, 0.0))
