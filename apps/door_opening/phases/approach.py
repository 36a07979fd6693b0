"""approach: plan the whole task by IK, then the arm to the plan's pre-grasp. Done when the QP reaches it."""

from __future__ import annotations

from romeo_sdk.control.posture import drive_to

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..machine import Outcome, Phase
from ..skills import hand, moves, plan


class Approach(Phase):
    name = "approach"

    def execute(self, ctx: DoorContext) -> Outcome:
        planned = plan.plan(ctx)
        hand.open_hand(ctx, ctx.arm.grip_spec.preshape_aperture)
        # joint space to the planned pre-grasp configuration (the hand stays 10 cm off the door),
        # then the QP, attracted to the planned grasp configuration, for the last few cm
        ac = ctx.cfg.approach
        if not drive_to(ctx.arm.chain, ctx.clock, ctx.q_plan[0], timeout=ac.joint_timeout_s,
                        tolerance=ac.joint_tolerance):
            raise PhaseError("the arm did not reach the planned pre-grasp configuration")
        cx.tick(ctx)
        loop = cx.loop(ctx)
        loop.sync()
        loop.wbc.reset_posture(ctx.q_plan[min(2, len(ctx.q_plan) - 1)])  # the plan's grasp configuration
        moves.move(ctx, plan.pregrasp_pose(ctx, ctx.handle), "pre-grasp pose", tol_pos=ac.pregrasp_tol_m)
        return Outcome(planned)
