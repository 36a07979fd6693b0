"""push: the held door back along its arc to shut (``skills.swing``), the latch bolt snapping in by itself;
where the held push stalls short, the hand lets go and the fist presses the rest. Done when the panel
reads shut."""

from __future__ import annotations

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..machine import Outcome, Phase
from ..skills import press, swing, ways


class Push(Phase):
    name = "push"

    def execute(self, ctx: DoorContext) -> Outcome:
        if ctx.press is None:
            try:
                return Outcome(swing.swing(ctx, ctx.cfg.close.angle, opening=False))
            except PhaseError as e:
                # the held handle's arc left the reach short of shut: let go, press the rest
                if not press.can_press(ctx) or (ctx.door_angle or 0.0) < ctx.cfg.close.shut:
                    raise
                cx.event(ctx, "push", "note", f"{e.reason}: the hand lets go and the fist presses the rest")
                ways.let_go(ctx)
                try:
                    press.approach_press(ctx, ctx.door_angle or 0.0)
                except PhaseError as e2:
                    raise PhaseError(f"{e.reason}; {e2.reason}") from None
        return Outcome(press.press_shut(ctx))
