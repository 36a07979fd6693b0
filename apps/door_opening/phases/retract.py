"""retract: the hand off the door and the arm to rest, by ways clear of the open panel; then the door,
looked at again, must still be open (an arm that pushed it back has failed)."""

from __future__ import annotations

import math

import numpy as np

from .. import context as cx
from ..context import DoorContext
from ..door_meter import DoorAngleMeter, DoorMeterConfig
from ..episode import PhaseError
from ..machine import Outcome, Phase
from ..skills import hand, panel, sense, ways


class Retract(Phase):
    name = "retract"

    def execute(self, ctx: DoorContext) -> Outcome:
        shape = to_rest(ctx)
        # the hand is clear: the door must still be where the pull left it. Look at the panel
        # beside the handle where the pull left it (the trunk that turned with the pull turned
        # the camera too, and at rest it may see only the floor)
        d = ctx.door
        settled = ctx.door_angle or 0.0
        S = d.swing(settled, ctx.hinge_radius)
        beside = d.axis_point + d.toward_hinge * float(np.mean(DoorMeterConfig().u_range))
        try:
            sense.look_at(ctx, S[:3, :3] @ beside + S[:3, 3])
            r = sense.reading(ctx, DoorAngleMeter(ctx.door), expect=ctx.door_angle)
            if r.inliers < ctx.cfg.meter.trust_inliers:
                # a view at rest mostly of the floor reads the panel wrong
                raise PhaseError(f"the panel is barely in view, {r.inliers} points")
            angle = r.angle
        except PhaseError as e:  # the arm at rest may hide the panel: say so, keep the settled angle
            ctx.door_angle = settled
            return Outcome(f"arm at rest{shape}; the door was not re-measured ({e.reason}); "
                           f"it was let go, still, at {math.degrees(settled):.1f} deg")
        if angle < ctx.cfg.pull.open_enough - ctx.cfg.pull.open_slack:
            raise PhaseError(f"after the retract the door is at {math.degrees(angle):.1f} deg: "
                             f"the arm pushed it back")
        ctx.door_angle = angle
        return Outcome(f"arm at rest{shape}; door still at {math.degrees(angle):.1f} deg")


def to_rest(ctx: DoorContext) -> str:
    """Off the door and to rest (see ``ways``); the hand opens there where it keeps clear of the panel.
    Returns what became of the hand, for the report."""
    ways.back_off(ctx)
    ways.to_rest(ctx)  # at the pre-shape still: straight fingers would reach further toward the panel
    shape = ""
    opens = True
    if ctx.fist:
        # it went to rest as a fist; it opens only where its open fingers keep clear of the panel
        opens = bool(np.all(panel.panel_gaps(ctx, cx.arm_q(ctx), fist=False) >= ctx.cfg.panel.finger_margin))
        ctx.off_grip = False
        shape = " (the hand went as a fist" + (")" if opens else ", and stays closed: open, it would touch the panel)")
    if opens:
        hand.open_hand(ctx, ctx.cfg.release.aperture)
    cx.tick(ctx)
    return shape
