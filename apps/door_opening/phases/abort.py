"""abort: where a failure no retry covers leads. Stop, let go, back away and rest: kinematics only,
nothing aimed at a perceived target; with no clear way off the door, hold still."""

from __future__ import annotations

from romeo_sdk.control.posture import drive_to
from romeo_sdk.errors import RomeoError

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..skills import arms, hand, ways


def abort(ctx: DoorContext, reason: str) -> None:
    cx.event(ctx, "abort", "start", reason)
    ctx.arm.chain.stop()
    try:
        hand.open_hand(ctx, ctx.arm.grip_spec.preshape_aperture)
        ctx.clock.sleep(ctx.cfg.retract.let_go_s)
        if ctx.door is not None and ctx.arm.loop is not None:
            try:
                ways.back_off(ctx)
            except PhaseError as e:
                # no clear way off the door: hold still rather than sweep the arm through it
                cx.event(ctx, "abort", "note", f"{e}; the arm holds where it is")
                return
        hand.open_hand(ctx, 1.0)
        if ctx.door is not None:
            ways.to_rest(ctx)
        else:
            rc = ctx.cfg.retract
            drive_to(ctx.arm.chain, ctx.clock, arms.posture(ctx, "rest"), timeout=rc.rest_timeout_s,
                     tolerance=rc.rest_tolerance)
    except (PhaseError, RomeoError) as e:
        cx.event(ctx, "abort", "failed", str(e))
    finally:
        ctx.arm.chain.stop()
