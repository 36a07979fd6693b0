"""over, grasp: the palm over the grip, then the hand closed while pressing onto it.

grasp is done when the aperture stalls on the grip (a hand that closes fully
holds nothing: a retry goes back to ``over``).
"""

from __future__ import annotations

import numpy as np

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
    press_along(ctx, T_press)
    ctx.clock.sleep(gc.settle_s)
    if not hand.holding(ctx):
        raise PhaseError(f"the hand closed on nothing (aperture {ctx.arm.hand.aperture():.2f})", retry=True)
    ctx.T_grasp = cx.loop(ctx).sync()
    if ctx.T_grasp_closed is None:
        ctx.T_grasp_closed = ctx.T_grasp.copy()
    return f"holding at aperture {ctx.arm.hand.aperture():.2f}"


def press_along(ctx: DoorContext, T_press: np.ndarray) -> None:
    """From where the hand is, along a line to ``T_press`` over ``grasp.press_s``, ending where it stalls.

    The press runs only until the fingers hold the grip (the 2017 "grasp
    while moving toward the door"). A held grip stops the hand; the press
    then ends as soon as the hand falls ``grasp.press_stall`` behind its
    path. A goal the held hand can no longer reach would have the QP chase
    it at every joint's speed limit, turning the arm about the stuck hand,
    until the weakest wrist joint is forced past its limit.
    """
    gc = ctx.cfg.grasp
    p0 = cx.loop(ctx).sync()[:3, 3].copy()

    def path(s: float) -> np.ndarray:
        G = T_press.copy()
        G[:3, 3] = p0 + (T_press[:3, 3] - p0) * min(1.0, s / gc.press_s)
        return G

    moves.follow(ctx, path, gc.press_s, lambda: None, stop=(0.0, gc.press_stall))
