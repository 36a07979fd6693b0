"""Swinging the held door along its arc: the pull that opens it and the push that closes it.

Each tick the goal is the *measured* hand turned a little further about the
current hinge estimate: a wrong hinge distance costs a tick's worth of error,
never an accumulated one, and the door's own arc corrects it. The panel is
measured a few times a second (``DoorAngleMeter``), and the held hand, whose
turn about the hinge is the door's, is the second sensor.

The pull goes through its stages in order, each ended by a check:

=========  ==================================================  ==============================
stage      what the hand does                                   it ends when
=========  ==================================================  ==============================
TUG        pulls with the lever still turned                    the hand has pulled
                                                                ``tug_distance``: the door must
                                                                have moved (else: still latched)
TURNED     follows the arc, the lever still turned              the door is past the latch's
                                                                re-engage zone (``unturn_after``):
                                                                the lever is let back
FOLLOW     follows the arc to the target (the end of the reach)  the target, confirmed by the
                                                                panel (``_there``), or a stall
EXTENDED   the same, after the lever was let back further        as FOLLOW
=========  ==================================================  ==============================

A push (closing) starts in FOLLOW. Where the pull ends short of its target
and of open enough, the lever is let back further once (EXTENDED) and the
reach walked again.
"""

from __future__ import annotations

import math
from enum import Enum

from .. import context as cx
from ..context import DoorContext
from ..door_meter import DoorAngleMeter
from ..episode import PhaseError
from . import hand, held, panel, plan, sense


class Stage(Enum):
    TUG = "tug"
    TURNED = "turned"
    FOLLOW = "follow"
    EXTENDED = "extended"


class Swing:
    """One swing of the held door to ``target`` rad (opening) or back to ``target`` (closing)."""

    def __init__(self, ctx: DoorContext, target: float, opening: bool) -> None:
        self.ctx, self.target, self.opening = ctx, target, opening
        cfg, d = ctx.cfg, ctx.door
        self.loop = cx.loop(ctx)
        self.meter = DoorAngleMeter(d)
        self.sign = 1.0 if opening else -1.0
        # what the held hand's turn is measured from: where this swing starts when opening,
        # the hand's pose on the closed door when closing
        self.T_ref = self.loop.sync() if opening else ctx.T_grasp_closed
        self.t0 = ctx.clock.now()
        self.last_read, self.best, self.best_t = -1.0, None, self.t0
        self.checks = 0  # times the panel has not confirmed the hand's "there"
        self.cut: float | None = None  # the target, where the arm's reach has cut it short
        self.angle = sense.read_door(ctx, self.meter)
        self.stage = Stage.TUG if opening else Stage.FOLLOW
        if opening:
            ctx.unturned_by = 0.0
            panel.bound_body_joints(ctx, target + cfg.pull.body_bound_past)
        self.now, self.T_now, self.held = self.t0, self.T_ref, 0.0

    # ------------------------------------------------------------ the loop
    def run(self) -> str:
        """The swing, at the pull's hand speed and drawn by the arc's plan; both end with it, however it ends."""
        wbc, cfg = self.loop.wbc, self.ctx.cfg
        with wbc.scoped(max_linear_speed=max(wbc.config.max_linear_speed, cfg.pull.speed * self.ctx.hinge_radius)):
            self.reach = plan.posture_for_arc(self.ctx, self.target - self.angle)
            return self._swing()

    def _swing(self) -> str:
        while True:
            self._measure()
            self._tug()
            self._let_lever_back()
            if self._there():
                if self._confirm():
                    continue
                break
            if self.now - self.best_t > self.ctx.cfg.pull.stall_s or self.now - self.t0 > self.ctx.cfg.pull.timeout_s:
                if self._unstall():
                    continue
                break
            self._advance()
        return self._finish()

    def _measure(self) -> None:
        """This tick's hand and, every ``meter_period_s``, the panel."""
        ctx, cfg = self.ctx, self.ctx.cfg
        self.now = ctx.clock.now()
        self.T_now = self.loop.sync()
        self.held = ctx.door.opening_angle(self.T_ref[:3, :3], self.T_now[:3, :3])
        if self.now - self.last_read >= cfg.meter.period_s:
            self.last_read = self.now
            r = self.meter.read(sense.read_frame(ctx, cfg.meter.resolution), expect=self.held)
            # a panel the turned camera barely sees reads wrong: take its angle only where the hand
            # agrees, and its hinge distance not at all
            seen = r.ok and r.inliers >= cfg.meter.trust_inliers
            if r.ok and (seen or not self.opening or abs(r.angle - self.held) <= cfg.meter.doubt):
                sense.log_door(ctx, r.angle)
                self.angle = r.angle
                lo, hi = cfg.pull.hinge_radius_range
                if seen and r.hinge_radius is not None and lo < r.hinge_radius < hi:
                    ctx.hinge_radius = r.hinge_radius
                ctx.door_angle = self.angle
        progress = self.sign * self.held
        if self.best is None or progress > self.best + cfg.pull.progress:
            self.best, self.best_t = progress, self.now

    def _tug(self) -> None:
        """TUG -> TURNED: once the hand has pulled ``tug_distance``, the door must have moved."""
        ctx, cfg = self.ctx, self.ctx.cfg
        if self.stage is not Stage.TUG or self.held * ctx.hinge_radius <= cfg.pull.tug_distance:
            return
        self.stage = Stage.TURNED
        ctx.arm.chain.stop()
        self.angle = self._read()
        if self.angle < cfg.pull.tug_min_angle:
            raise PhaseError(f"the door did not move after a {100 * cfg.pull.tug_distance:.0f} cm tug "
                             f"(panel at {math.degrees(self.angle):.1f} deg): {held.latched_why(ctx)}", retry=True)

    def _let_lever_back(self) -> None:
        """TURNED -> FOLLOW: well past the latch's re-engage zone, the lever goes back toward rest."""
        ctx, d = self.ctx, self.ctx.door
        if not (self.opening and self.stage is Stage.TURNED and max(self.angle, self.held) >= ctx.cfg.unturn.after):
            return
        self.stage = Stage.FOLLOW
        ctx.arm.chain.stop()
        self.angle = self._read()
        held.unturn(ctx, self.angle)
        # read the door again: a door the unturn let swing back would otherwise put the arc's
        # start, and what the hand says, off by that much
        self.angle = self._read()
        panel.bound_body_joints(ctx, self.target + ctx.cfg.pull.body_bound_past)  # with the hinge the swing showed
        self.reach = plan.posture_for_arc(ctx, self.target - self.angle)
        self.T_ref = d.swing(-self.angle, ctx.hinge_radius) @ self.loop.sync()  # the unturned hand, door closed
        self.best, self.best_t = None, ctx.clock.now()
        if self.reach < self.target - self.angle - 1e-3:  # (rounding)
            # the arm runs out of reach before the door gets there: pull to the end of the reach
            self.target, self.cut = self.angle + self.reach, self.target

    def _there(self) -> bool:
        cfg = self.ctx.cfg
        if self.opening:
            return max(self.angle, self.held) >= self.target - cfg.pull.there
        return self.angle <= self.target + cfg.close.there and self.held <= cfg.close.there

    def _confirm(self) -> bool:
        """At the target: hold the door still, and go on (True) where the panel says it is short."""
        ctx, cfg = self.ctx, self.ctx.cfg
        ctx.arm.chain.stop()
        # hold on until the door is still: a door let go while it swings coasts on, into the arm or
        # shut (the stopped hand absorbs its momentum through the grasp)
        ctx.clock.sleep(cfg.pull.settle_s)
        self.angle = self._read()
        if self.opening and self.angle < self.target - cfg.pull.confirm_tol and self.checks < cfg.pull.confirms:
            # the hand said the door was there, the panel says it is not: what the hand's turn is
            # measured from was off. Measure it from the panel from here on, and pull on
            self.checks += 1
            self.T_ref = ctx.door.swing(-self.angle, ctx.hinge_radius) @ self.loop.sync()
            self.best, self.best_t = None, ctx.clock.now()
            return True
        if self._extends():
            self._extend()
            if self.reach > cfg.pull.reach_left:
                self.target, self.checks = self.angle + min(self.reach, (self.cut or self.target) - self.angle), 0
                return True
        return False

    def _unstall(self) -> bool:
        """Stalled or out of time: go on (True) after letting the lever back, stop (False) where the door is
        far enough, else fail saying why."""
        ctx, cfg = self.ctx, self.ctx.cfg
        ctx.arm.chain.stop()
        self.angle = self._read()
        if self._extends():
            self._extend()
            if self.reach > cfg.pull.reach_left:
                self.target = self.angle + min(self.reach, (self.cut or self.target) - self.angle)
                return True
        if self.opening and self.angle >= cfg.pull.open_enough - cfg.pull.open_slack:  # as the reach's end is judged
            return False
        if not self.opening and self.angle <= cfg.close.shut:
            return False
        deg = math.degrees(self.angle)
        if self.stage is Stage.TUG and self.angle < cfg.pull.tug_min_angle:
            raise PhaseError(f"the door did not move under a pull (panel at {deg:.1f} deg): "
                             f"{held.latched_why(ctx)}", retry=True)
        if self.stage is Stage.TUG:  # a door that moved is not latched: the hand did not keep up with it
            raise PhaseError(f"the door moved to {deg:.1f} deg, then stopped before the "
                             f"hand had pulled it {100 * cfg.pull.tug_distance:.0f} cm", retry=True)
        why = "stalled" if self.now - self.best_t > cfg.pull.stall_s else "timed out"
        raise PhaseError(f"the door stopped at {deg:.1f} deg ({why}), target {math.degrees(self.target):.0f} deg")

    def _advance(self) -> None:
        """One tick along the arc: the measured hand turned a little further about the hinge."""
        ctx, cfg = self.ctx, self.ctx.cfg
        lead = self.sign * min(cfg.pull.lead, cfg.pull.speed * cfg.pull.lead_time)
        if not self.opening:
            lead = -min(cfg.pull.lead, max(self.held, cfg.close.lead_min))
        T_goal = ctx.door.swing(lead, ctx.hinge_radius) @ self.T_now
        hand.held_step(ctx, self.loop, self.loop.wbc.step_pose(T_goal, limit_speed=True), "swing")

    def _finish(self) -> str:
        ctx, cfg = self.ctx, self.ctx.cfg
        ctx.door_angle = self.angle
        if self.opening and self.angle < cfg.pull.open_enough - cfg.pull.open_slack:
            raise PhaseError(f"the arm can follow the door only to {math.degrees(self.angle):.1f} deg "
                             f"(needs {math.degrees(cfg.pull.open_enough):.0f}): the rest of the arc is out of reach")
        lever = (f", lever let back {math.degrees(ctx.unturned_by):.0f} of {math.degrees(ctx.turned):.0f} deg"
                 if self.opening else "")
        return (f"door at {math.degrees(self.angle):.1f} deg (panel), hand says {math.degrees(self.held):.1f}, "
                f"hinge {ctx.hinge_radius:.2f} m from the handle{lever}")

    # ------------------------------------------------------------ helpers
    def _held_now(self) -> float:
        """What the held hand says now: its turn about the hinge since ``T_ref``."""
        return self.ctx.door.opening_angle(self.T_ref[:3, :3], self.loop.sync()[:3, :3])

    def _read(self) -> float:
        # the held hand is a second sensor only while opening: the close may hold the handle in
        # another grip than the one its reference was taken with
        if self.opening:
            return sense.read_held(self.ctx, self.meter, self._held_now())
        return sense.read_door(self.ctx, self.meter, self._held_now())

    def _extends(self) -> bool:
        """The pull ended short of its target (the one the reach cut short, if it did) and of open enough,
        the lever not yet let back to rest but for a few degrees: it may be let back further, once.
        Not where it is open enough: pulled on from there, a wrist went past its limit."""
        ctx, cfg = self.ctx, self.ctx.cfg
        return (self.opening and self.stage is Stage.FOLLOW
                and self.angle < min(self.cut or self.target, cfg.pull.open_enough) - cfg.pull.extend_short
                and ctx.turned - ctx.unturned_by > cfg.unturn.final_leave + cfg.pull.extend_room)

    def _extend(self) -> None:
        """FOLLOW -> EXTENDED: the lever let back to rest but for a few degrees leaves the wrist more of the
        arc; the pull then goes to the new end of the reach, not on to a stall at its edge."""
        ctx = self.ctx
        goal = self.cut or self.target
        held.unturn(ctx, self.angle, leave=ctx.cfg.unturn.final_leave)
        self.angle = self._read()
        self.reach = plan.posture_for_arc(ctx, goal - self.angle)
        self.T_ref = ctx.door.swing(-self.angle, ctx.hinge_radius) @ self.loop.sync()
        self.stage = Stage.EXTENDED
        self.best, self.best_t, self.t0 = None, ctx.clock.now(), ctx.clock.now()


def swing(ctx: DoorContext, target: float, opening: bool) -> str:
    """Swing the held door to ``target`` rad (see ``Swing``); the detail the phase reports."""
    return Swing(ctx, target, opening).run()


def open_door(ctx: DoorContext):
    """The handle where the swing left it (the door does not move once released)."""
    from ..geometry import DoorGeometry

    d = ctx.door
    T = d.swing(ctx.door_angle or 0.0, ctx.hinge_radius) @ d.T_base_handle
    return DoorGeometry(T, d.length, d.standoff, d.up)


__all__ = ["Stage", "Swing", "open_door", "swing"]
