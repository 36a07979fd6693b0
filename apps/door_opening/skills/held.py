"""The held lever: turning it at a speed about its axis, and letting it back once the latch is clear."""

from __future__ import annotations

import math

import numpy as np

from romeo_sdk.geometry import motion_axis, pose_error, so3_log

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..geometry import rotation_about_line
from . import hand, moves


def rotate_held(ctx: DoorContext, axis: np.ndarray, point: np.ndarray, angle: float, T0: np.ndarray, duration: float,
                yield_room: float = 0.0) -> tuple[float, str]:
    """Rotate the held hand by ``angle`` (> 0) about the line (``axis``, ``point``), at a speed, not along a path.

    Each tick asks the QP for one tick of the rotation's twist from where
    the hand is measured, and progress is the hand's measured rotation
    since ``T0``. A path fixed at the start (the hand goal at each angle)
    puts every millimetre the perceived axis is off into the goal; through
    the rigid grasp the lever holds the hand on its true arc, the QP chases
    the difference at full speed, and the weakest wrist joint saturates and
    is driven back. A twist does not accumulate the error, but through a held
    lever any velocity the lever cannot follow is still fought out between
    the servos. So once the hand has turned ``turn.refine_from``, the line is
    re-estimated from the hand's own measured motion (the screw axis of
    ``T0`` to now), which is the true axis wherever the grasp holds.

    Ends at ``angle`` (within ``turn.tolerance``), or when the hand has not
    gained ``turn.progress`` in ``turn.stall_s``, or after
    ``turn.timeout_share`` times ``duration``, or (``yield_room`` > 0) where
    a joint is driven against its command toward a limit that near
    (``back_driven``). Returns the angle made and why it ended short ("").
    """
    loop = cx.loop(ctx)
    turn = _Turn(ctx, axis, point, angle, T0, duration, yield_room)
    # a joint past its bound stays there, no further: brought back at the QP's return speed
    # while the lever holds the hand, it is fought back by the rest of the arm, and the turn stalls
    try:
        with loop.wbc.scoped(return_speed=0.0):
            why = None
            while why is None:
                why = turn.step()
    finally:
        ctx.arm.chain.stop()
    return turn.turned, why


class _Turn:
    """One rotation of the held hand, a tick at a time (see ``rotate_held``)."""

    def __init__(self, ctx: DoorContext, axis: np.ndarray, point: np.ndarray, angle: float, T0: np.ndarray,
                 duration: float, yield_room: float) -> None:
        self.ctx, self.loop, self.angle, self.T0, self.duration = ctx, cx.loop(ctx), angle, T0, duration
        self.yield_room = yield_room
        self.n0 = np.asarray(axis, float) / np.linalg.norm(axis)
        self.n, self.c = self.n0.copy(), np.asarray(point, float).copy()
        self.rate = angle / duration
        self.t0 = ctx.clock.now()
        self.turned, self.best, self.best_t = 0.0, 0.0, self.t0
        self.against: dict[str, int] = {}

    def step(self) -> str | None:
        """One tick: ``None`` to go on, ``""`` at the angle, else why the turn ended short."""
        ctx, tc = self.ctx, self.ctx.cfg.turn
        T_now = self.loop.sync()
        w_rel = so3_log(T_now[:3, :3] @ self.T0[:3, :3].T)
        self.turned = float(w_rel @ self.n0)
        left = self.angle - self.turned
        if left < tc.tolerance:
            return ""
        now = ctx.clock.now()
        if self.turned > self.best + tc.progress:
            self.best, self.best_t = self.turned, now
        if now - self.best_t > tc.stall_s:
            return f"stalled after {now - self.t0:.1f} s"
        if now - self.t0 > tc.timeout_share * self.duration:
            return f"timed out after {now - self.t0:.1f} s"
        if self.turned >= tc.refine_from:
            self.n, self.c = screw_axis(self.T0, T_now, self.n0, self.c)
        t = now - self.t0
        # a short ramp up, and a slow-down over the last few degrees (turn.gain per s)
        w = self.n * min(self.rate * min(1.0, tc.ramp_start + t / tc.ramp_s), tc.gain * left)
        res = self.loop.wbc.step_twist(np.concatenate([np.cross(w, T_now[:3, 3] - self.c), w]))
        hand.held_step(ctx, self.loop, res, "turn")
        if self.yield_room > 0 and moves.back_driven(ctx, res, self.against, self.yield_room):
            return "a joint was driven back toward its limit"
        return None


def turn_lever(ctx: DoorContext, angle: float, T0: np.ndarray) -> float:
    """Turn the held lever down by ``angle`` about its axis (see ``rotate_held``); raises if it stalls short."""
    d = ctx.door
    turned, why = rotate_held(ctx, d.normal * d.turn_sign(), d.axis_point, angle, T0, ctx.cfg.turn.time_s)
    if why and turned < ctx.cfg.turn.check_share * angle:
        raise PhaseError(f"the lever turned only {math.degrees(turned):.0f} of {math.degrees(angle):.0f} deg "
                         f"({why})", retry=True)
    return turned


def unturn(ctx: DoorContext, door_angle: float, leave: float | None = None) -> None:
    """The latch is clear: let the lever back toward rest, so the wrist has its range for the pull.

    It goes back as far as ``unturn_reach`` finds room for, and stops early
    where a joint is driven against its command (``back_driven``): the
    pull then starts with the lever partly turned, which costs reach, not
    safety. ``leave``: how far short of rest the lever stays (``unturn.short``
    by default); a second call lets it back further from where the first
    left it.
    """
    d = ctx.door
    S = d.swing(door_angle, ctx.hinge_radius)
    axis_n, axis_p = S[:3, :3] @ d.normal, S[:3, :3] @ d.axis_point + S[:3, 3]
    T0 = cx.loop(ctx).sync()
    before = ctx.unturned_by
    leave = ctx.cfg.unturn.short if leave is None else leave
    want = -d.turn_sign() * max(0.0, ctx.turned - before - leave)
    back, q_end = unturn_reach(ctx, axis_n, axis_p, want, T0)
    if abs(back) < 1e-6:
        return
    # the posture that draws the QP is the arc's end for the turned hand: toward the walk's last
    # configuration instead, or it drags the wrist to the far end of its range on the way back
    loop = cx.loop(ctx)
    loop.wbc.reset_posture(q_end)
    loop.wbc.set_posture_weight(ctx.cfg.plan.arc_posture_weight)
    made, _ = rotate_held(ctx, axis_n * math.copysign(1.0, back), axis_p, abs(back), T0,
                          ctx.cfg.turn.time_s * ctx.cfg.unturn.time_share * abs(back) / max(abs(want), 1e-9),
                          yield_room=ctx.cfg.backdrive.room)
    ctx.unturned_by = before + max(0.0, made)


def unturn_reach(ctx: DoorContext, axis_n: np.ndarray, axis_p: np.ndarray, want: float, T0: np.ndarray
                  ) -> tuple[float, dict[str, float]]:
    """How much of the unturn ``want`` (rad) the arm makes with every joint ``unturn.joint_room`` clear.

    The IK walks the lever back in ``unturn.step`` steps from the arm's configuration,
    so it stays on the branch the QP starts on; a step that needs a joint
    nearer its limit than the room ends the walk. A held lever leaves the
    wrist no slack: a joint the walk took to its limit, the QP would hold
    there against the lever and the door. Returns the angle made, with its
    configuration (the QP's posture for the way back).
    """
    ik, joints = ctx.ik, ctx.arm.chain.joint_names
    tip = cx.loop(ctx).wbc.arm.tip_frame
    q0 = cx.arm_q(ctx)
    uc = ctx.cfg.unturn
    room = uc.joint_room
    saved = dict(ik.bounds)
    lo_hi = ik.limits(joints)
    for j in joints:  # a joint already inside the room may stay where it is, no further
        lo, hi = lo_hi[j]
        a, b = min(q0[j], lo + room), max(q0[j], hi - room)
        if j in saved:
            a, b = max(a, saved[j][0]), min(b, saved[j][1])
        ik.bounds[j] = (a, max(a, b))
    try:
        ik.set(q0)
        steps = max(1, math.ceil(abs(want) / uc.step))
        done, q_done = 0.0, q0
        for k in range(1, steps + 1):
            a = want * k / steps
            T = rotation_about_line(axis_n, axis_p, a) @ T0
            ik.reach(tip, joints, T, rot_weight=1.0, iterations=uc.iterations)
            pe, oe = pose_error(ik.T_base(tip), T)
            if not moves.reached(ctx, pe, oe):
                break
            done, q_done = a, ik.positions(joints)
    finally:
        ik.bounds.clear()
        ik.bounds.update(saved)
    return done, q_done


def latched_why(ctx: DoorContext) -> str:
    if ctx.turn_plan < ctx.cfg.turn.angle - 1e-9:
        return (f"still latched or locked (the lever could be turned only {math.degrees(ctx.turn_plan):.0f} "
                f"of {math.degrees(ctx.cfg.turn.angle):.0f} deg: the rest is out of the arm's reach)")
    return "still latched or locked"


def screw_axis(T0: np.ndarray, T1: np.ndarray, n_prior: np.ndarray, c_prior: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The line a rigid motion from ``T0`` to ``T1`` turns about: its direction and the point nearest ``c_prior``.

    The motion's axis point nearest the origin (``romeo_sdk.geometry.motion_axis``)
    is moved along the axis to the one nearest the prior. The direction keeps
    the sign of ``n_prior``; a motion too small to show an axis keeps the prior.
    """
    th, n, c = motion_axis(T0, T1)
    if th < 1e-6:
        return n_prior, c_prior
    n = n if n @ n_prior >= 0 else -n
    return n, c + n * float(n @ (c_prior - c))
