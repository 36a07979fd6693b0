"""pbvs: servo the hand onto ``handle ∘ pre-grasp``, the handle re-perceived a few times a second.

Done within ``pbvs_tolerance_m`` / ``pbvs_tolerance_rad``; a servo that ends
within a centimetre is good enough for the IK moves that follow.
"""

from __future__ import annotations

import math

import numpy as np

from romeo_sdk.control.pbvs import PBVSConfig, servo

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..geometry import DoorGeometry
from ..machine import Outcome, Phase
from ..skills import plan, sense


class Pbvs(Phase):
    name = "pbvs"

    def execute(self, ctx: DoorContext) -> Outcome:
        pc = ctx.cfg.pbvs
        period, state = pc.reperceive_s, {"t": -1.0}

        def goal() -> np.ndarray:
            now = ctx.clock.now()
            if now - state["t"] >= period:
                state["t"] = now
                frame = sense.read_frame(ctx)
                est = ctx.localizer.localize(frame)
                if est.ok:
                    T = frame.T_base_camera @ est.T_camera_handle
                    ctx.door = DoorGeometry(T, ctx.door.length, ctx.door.standoff, ctx.door.up)
            cx.tick(ctx)
            return plan.pregrasp_pose(ctx, ctx.door)

        rep = servo(cx.loop(ctx), goal, PBVSConfig(tol_position=pc.tolerance_m, tol_rotation=pc.tolerance_rad,
                                                   timeout=pc.timeout_s))
        if not rep.ok and rep.position_error > pc.accept_m:
            raise PhaseError(f"PBVS did not converge: {rep.outcome}, {1000 * rep.position_error:.0f} mm off "
                             f"{rep.reason}")
        sense.log_tf(ctx, "handle_estimate", ctx.door.T_base_handle)
        sense.log_door(ctx, 0.0)
        return Outcome(f"{rep.outcome} at {1000 * rep.position_error:.1f} mm, "
                       f"{math.degrees(rep.orientation_error):.1f} deg")
