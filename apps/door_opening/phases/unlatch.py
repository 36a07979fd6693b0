"""unlatch: turn the held lever down about its axis (as perceived, then as the hand's own motion shows it).

Done when the lever has turned ``turn_check_share`` of the planned angle: as
perceived, or as the held hand turned where the hand hides the lever. Short of
that (a slipped grip) it is retried from ``over``.
"""

from __future__ import annotations

import math

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..geometry import angle_between
from ..machine import Outcome, Phase
from ..skills import hand, held, plan, sense


class Unlatch(Phase):
    name = "unlatch"

    def execute(self, ctx: DoorContext) -> Outcome:
        angle = ctx.turn_plan
        T0 = cx.loop(ctx).sync()
        d = ctx.door
        with cx.loop(ctx).wbc.scoped():  # the turn's plan draws the QP for the turn only
            plan.posture_toward(ctx, d.turn(angle) @ T0)
            held.turn_lever(ctx, angle, T0)
        # the lever angle, as perceived; the held hand's turn when the hand hides the lever
        frame = sense.read_frame(ctx)
        est = ctx.localizer.localize(frame)
        T_now = cx.loop(ctx).sync()
        fk_turn = abs(angle_between(T0[:3, 0], T_now[:3, 0], d.normal))
        source, turned = "hand", fk_turn
        if est.ok and est.track.value == "tracking" and "occlu" not in est.reason:
            x = (frame.T_base_camera @ est.T_camera_handle)[:3, 0]
            seen = abs(angle_between(d.lever_dir, x, d.normal))
            # a lever half hidden by the hand can fit short; trust it only where it agrees with the hand
            if abs(seen - fk_turn) < ctx.cfg.turn.agree:
                turned, source = seen, "perceived lever"
            else:
                source = f"hand; the half-hidden lever looked {math.degrees(seen):.0f} deg"
        hand.check_grasp(ctx)
        ctx.turned = fk_turn
        if turned < ctx.cfg.turn.check_share * angle:
            raise PhaseError(f"the lever turned only {math.degrees(turned):.0f} of {math.degrees(angle):.0f} deg "
                             f"({source})", retry=True)
        return Outcome(f"lever turned {math.degrees(turned):.0f} deg ({source})")
