"""The close's own phases: close_approach, close_grasp, close_release, close_retract (``push`` is apart).

close_approach plans a grasp on the handle where the door is now and goes to
it by a way clear of the open panel; where that handle is out of reach, the
fist will press the panel shut instead (``skills.press``), and close_grasp and
close_release have nothing to do.
"""

from __future__ import annotations

from .. import context as cx
from ..context import DoorContext
from ..door_meter import DoorAngleMeter
from ..episode import PhaseError
from ..machine import Outcome, Phase
from ..skills import hand, moves, plan, press, sense, swing, ways
from .grasp import grasp_grip
from .release import release
from .retract import to_rest


class CloseApproach(Phase):
    name = "close_approach"

    def execute(self, ctx: DoorContext) -> Outcome:
        """The handle where the pull left it; a new plan for grasping it there and pushing it shut."""
        # the handle is placed from the shut door at the door's angle measured now (a grasp
        # that missed may have nudged the door)
        try:
            sense.read_door(ctx, DoorAngleMeter(ctx.door))
        except PhaseError:
            pass  # the panel is hidden: the angle the door was let go at stands
        ctx.open_handle = swing.open_door(ctx)
        angle = ctx.door_angle or 0.0
        ctx.press = None
        try:
            return Outcome(_approach_grasp(ctx, angle))
        except PhaseError as e:
            if e.retry or not press.can_press(ctx):
                raise
            cx.event(ctx, "close_approach", "note", f"{e.reason}: the fist will press the panel shut instead")
            ctx.arm.chain.stop()
            try:
                return Outcome(f"{e.reason}; instead {press.approach_press(ctx, angle)}")
            except PhaseError as e2:
                raise PhaseError(f"{e.reason}; {e2.reason}") from None


def _approach_grasp(ctx: DoorContext, angle: float) -> str:
    planned = plan.plan(ctx, arc=tuple(-share * angle for share in ctx.cfg.close.arc), turn=False,
                        back=ctx.cfg.close.pregrasp_back)
    hand.open_hand(ctx, ctx.arm.grip_spec.preshape_aperture)
    T_pre = plan.pregrasp_pose(ctx, ctx.handle, ctx.cfg.close.pregrasp_back)
    # the planned pre-grasp configuration, in joint space (an IK from the arm at rest often
    # stalls short of it), by a way that clears the open panel
    ways.drive_clear(ctx, ctx.q_plan[0], "pre-grasp pose on the open door")
    moves.ik_move(ctx, T_pre, "pre-grasp pose on the open door")
    moves.ik_move(ctx, plan.over_pose(ctx, ctx.handle), "over the handle of the open door")
    return planned


class CloseGrasp(Phase):
    name = "close_grasp"

    def execute(self, ctx: DoorContext) -> Outcome:
        if ctx.press is not None:
            return Outcome("nothing to hold: the fist presses the panel")
        moves.ik_move(ctx, plan.over_pose(ctx, ctx.handle), "over the handle of the open door")
        return Outcome(grasp_grip(ctx))


class CloseRelease(Phase):
    name = "close_release"

    def execute(self, ctx: DoorContext) -> Outcome:
        if ctx.press is not None:
            return Outcome("nothing held")
        return Outcome(release(ctx))


class CloseRetract(Phase):
    name = "close_retract"

    def execute(self, ctx: DoorContext) -> Outcome:
        return Outcome(f"arm at rest{to_rest(ctx)}")
