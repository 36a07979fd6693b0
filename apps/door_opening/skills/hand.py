"""The hand: whether it holds, opening it, closing it to a fist (whose box the panel checks use)."""

from __future__ import annotations

import numpy as np

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError


def holding(ctx: DoorContext) -> bool:
    return ctx.arm.hand.aperture() > ctx.cfg.grasp.holding_min_aperture


def check_grasp(ctx: DoorContext) -> None:
    if not holding(ctx):
        ctx.arm.chain.stop()
        raise PhaseError(f"grasp lost: the hand closed to {ctx.arm.hand.aperture():.2f} "
                          f"(holding needs > {ctx.cfg.grasp.holding_min_aperture})", retry=True)


def held_step(ctx: DoorContext, loop, res, what: str) -> None:
    """One QP step sent while the hand holds the handle, the tick counted and the grip checked after it.

    A step the QP refused stops the arm at once and fails the phase: moving on
    with part of a step would drag the held handle off its arc.
    """
    if not res.ok:
        ctx.arm.chain.stop()
        raise PhaseError(f"the QP refused the {what}: {res.reason}")
    loop.send(res)
    cx.tick(ctx)
    check_grasp(ctx)


def open_hand(ctx: DoorContext, aperture: float) -> None:
    ctx.arm.hand.set_aperture(aperture)
    ctx.fist = ctx.off_grip = False


def close_fist(ctx: DoorContext, wait: bool = False, off_grip: bool = False) -> None:
    """Close the empty hand: its curled fingers (``fist_box``) reach less far than the pre-shape's.

    ``off_grip``: the panel checks also keep the fist off the grip from now on.
    """
    ctx.arm.hand.set_aperture(0.0)
    ctx.fist, ctx.off_grip = True, off_grip
    if wait:
        r = ctx.cfg.retract
        t_end = ctx.clock.now() + r.fist_wait_s
        while ctx.arm.hand.aperture() > r.fist_closed and ctx.clock.now() < t_end:
            ctx.clock.sleep(ctx.cfg.motion.poll_s)


def fist_corners(ctx: DoorContext) -> np.ndarray:
    """The eight corners of the closed hand's ``fist_box``, in the tip frame."""
    lo, hi = (np.asarray(c, float) for c in ctx.arm.grip_spec.fist_box)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
