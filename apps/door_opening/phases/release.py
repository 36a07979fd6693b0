"""release: open the hand, to the pre-shape only. Done when the aperture is open."""

from __future__ import annotations

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..machine import Outcome, Phase
from ..skills import hand


class Release(Phase):
    name = "release"

    def execute(self, ctx: DoorContext) -> Outcome:
        return Outcome(release(ctx))


def release(ctx: DoorContext) -> str:
    # only to the pre-shape: fully open, straight fingers would sweep into the panel behind the grip
    hand.open_hand(ctx, ctx.arm.grip_spec.preshape_aperture)
    ctx.clock.sleep(ctx.cfg.release.wait_s)
    cx.tick(ctx)
    if ctx.arm.hand.aperture() < ctx.cfg.release.open_share * ctx.arm.grip_spec.preshape_aperture:
        raise PhaseError(f"the hand did not open (aperture {ctx.arm.hand.aperture():.2f})")
    return f"hand open at {ctx.arm.hand.aperture():.2f}"
