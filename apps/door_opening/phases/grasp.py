"""over, grasp: the palm over the grip, then the hand closed while pressing onto it.

grasp is done when the aperture stalls on the grip (a hand that closes fully
holds nothing: a retry goes back to ``over``).
"""

from __future__ import annotations

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..geometry import DoorGeometry
from ..machine import Outcome, Phase
from ..skills import hand, moves, plan


class Over(Phase):
    name = "over"

    def execute(self, ctx: DoorContext) -> Outcome:
        hand.open_hand(ctx, ctx.arm.grip_spec.preshape_aperture)
        moves.ik_move(ctx, plan.over_pose(ctx, ctx.handle), "over the handle")
        return Outcome("palm over the grip")


class Grasp(Phase):
    name = "grasp"

    def execute(self, ctx: DoorContext) -> Outcome:
        return Outcome(grasp_grip(ctx))


def grasp_grip(ctx: DoorContext) -> str:
    """Onto the grip, closing while pressing; the hand's pose on it is kept (``T_grasp``)."""
    gc = ctx.cfg.grasp
    T_g = plan.grasp_pose(ctx, ctx.handle)
    moves.ik_move(ctx, T_g, "onto the grip")
    ctx.arm.hand.set_aperture(0.0, speed=1.0)
    # never press the fingers into the door: only what the clearance leaves
    depth = max(0.0, min(gc.press, plan.clearance(ctx, T_g) - gc.press_clearance))
    T_press = DoorGeometry.offset_pose(T_g, palm_out=-depth)
    # press onto the grip only until the fingers start to wrap it (the 2017 "grasp while moving
    # toward the door"); pushing on after the grip is held would force the wrist past its limits
    moves.follow(ctx, lambda t: T_press, gc.press_s, lambda: None)
    ctx.clock.sleep(gc.settle_s)
    if not hand.holding(ctx):
        raise PhaseError(f"the hand closed on nothing (aperture {ctx.arm.hand.aperture():.2f})", retry=True)
    ctx.T_grasp = cx.loop(ctx).sync()
    if ctx.T_grasp_closed is None:
        ctx.T_grasp_closed = ctx.T_grasp.copy()
    return f"holding at aperture {ctx.arm.hand.aperture():.2f}"
