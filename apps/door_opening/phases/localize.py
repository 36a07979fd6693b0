"""localize: the handle, until ``localize_frames`` frames agree; then the arm on the perceived hinge's side.

With nothing usable in view, the head looks with the other arm's look posture
and pans (``look_pans``), a bounded number of times. Fails with the most
frequent reason the localizer gave.
"""

from __future__ import annotations

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..machine import Outcome, Phase
from ..skills import arms, sense


class Localize(Phase):
    name = "localize"

    def execute(self, ctx: DoorContext) -> Outcome:
        reasons: list[str] = []
        views = [(pan, arm) for pan in ctx.cfg.look.pans for arm in arms.arms_to_try(ctx)]
        for k, (pan, arm) in enumerate(views):
            if k > 0:
                where = f" toward the {ctx.robot.profile.arms[arm].side or arm} side" if arm != views[0][1] else ""
                cx.event(ctx, "localize", "note", f"nothing usable in view; head{where}, panned by {pan:+.2f} rad")
                sense.look(ctx, pan, arm)
            done = sense.localize_here(ctx, reasons)
            if done is not None:
                arms.arm_for_hinge(ctx)
                return Outcome(f"{done}; {ctx.arm.name}" if ctx.cfg.arm is None else done)
        why = max(set(reasons), key=reasons.count) if reasons else "estimates did not agree"
        raise PhaseError(f"no handle found in {len(views)} head poses: {why}")
