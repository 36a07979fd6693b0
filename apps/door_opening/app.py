"""DoorOpeningApp: the door task as phases on ``romeo_sdk`` interfaces, run by a state machine.

The phases, their closing checks and where each outcome leads are in
``graph.py`` (one screen); each phase is a file of ``phases/``, the steps
they share are ``skills/``, the state they share is ``context.py``, and every
number is in the configuration (``config.py``, ROMEO's values in
``robots/romeo.toml``). Nothing here reads ground truth: each check is made
from the robot's own sensors.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from romeo_sdk.control.ik import KinematicIK
from romeo_sdk.perception import make_localizer
from romeo_sdk.robot import Robot

from .config import DoorAppConfig
from .context import DoorContext, PhaseHook
from .episode import EpisodeResult, PhaseError
from .graph import CLOSE, CLOSE_PHASES, OPEN, OPEN_PHASES
from .machine import Machine
from .phases import PHASES
from .phases.abort import abort
from .skills.arms import arm_in_use


class DoorOpeningApp:
    def __init__(self, robot: Robot, config: DoorAppConfig | None = None, on_phase: PhaseHook | None = None,
                 before_phase: Callable[[str], None] | None = None, on_tick: Callable[[str], None] | None = None
                 ) -> None:
        cfg = (config or DoorAppConfig.for_robot(robot.profile.name)).checked()
        arm, grasp = arm_in_use(robot, cfg, cfg.arm or next(iter(robot.profile.arms)))
        self.ctx = DoorContext(
            robot=robot, cfg=cfg, clock=robot.clock, camera=next(iter(robot.cameras.values())),
            head=next(iter(robot.heads.values()), None), localizer=make_localizer("ours", **cfg.perception),
            ik=KinematicIK(robot.model, margin=cfg.plan.margin), arm=arm, grasp=grasp,
            on_phase=on_phase, on_tick=on_tick, hinge_radius=cfg.pull.hinge_radius_guess, turn_plan=cfg.turn.angle)
        self.before_phase = before_phase  # --step: wait for a key press

    @property
    def cfg(self) -> DoorAppConfig:
        return self.ctx.cfg

    def run(self, close: bool = False) -> EpisodeResult:
        ctx = self.ctx
        t_sim0, t_wall0 = ctx.clock.now(), time.perf_counter()
        result = EpisodeResult(success=False, door_angle_rad=None)
        # what `romeo replay` needs to re-run it
        ctx.robot.events.add_metadata("romeo.app", {"app": "door_opening", "close": "true" if close else "false",
                                                    "config": ctx.cfg.to_json()})
        machine = Machine(ctx, PHASES, result, self.before_phase)
        try:
            machine.run(OPEN)
            result.success, result.door_angle_rad = True, ctx.door_angle
            if close:
                machine.run(CLOSE)
                result.close_success, result.close_angle_rad = True, ctx.door_angle
        except PhaseError as e:
            result.failure_reason, result.failed_phase = e.reason, ctx.phase
            if ctx.phase in CLOSE_PHASES:
                result.close_success, result.close_angle_rad = False, ctx.door_angle
            abort(ctx, e.reason)
        finally:
            if ctx.arm.loop is not None:  # the door's bounds on the body end with the episode
                ctx.arm.loop.wbc.clear_bounds()
            ctx.ik.bounds.clear()
        result.sim_time_s = ctx.clock.now() - t_sim0
        result.wall_time_s = time.perf_counter() - t_wall0
        return result


__all__ = ["CLOSE_PHASES", "OPEN_PHASES", "DoorOpeningApp"]
