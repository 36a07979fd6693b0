"""Moving the hand: to a pose (QP or IK), along a path in time, along a straight line clear of the panel."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from romeo_sdk.control.posture import drive_to
from romeo_sdk.control.whole_body import ControlResult
from romeo_sdk.geometry import pose_error

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from . import panel


def move(ctx: DoorContext, T_goal: np.ndarray, what: str, timeout: float | None = None,
         tol_pos: float | None = None) -> None:
    """Hand to ``T_goal`` by the QP (the configuration's tolerances unless given)."""
    m = ctx.cfg.motion
    rep = cx.loop(ctx).move_to(T_goal, timeout=timeout or m.move_timeout_s,
                               tol_pos=m.move_tol_m if tol_pos is None else tol_pos, tol_rot=m.move_tol_rad)
    cx.tick(ctx)
    if not rep.ok:
        raise PhaseError(f"{what}: {rep.outcome} ({rep.reason or f'{1000 * rep.position_error:.0f} mm off'})")


def ik_move(ctx: DoorContext, T_goal: np.ndarray, what: str, rot_weight: float = 1.0) -> None:
    """Hand to ``T_goal`` by a joint-space move to an IK solution from where the arm is now.

    Used while nothing is held: a short joint-space move cannot stall on a
    wrist limit the way a greedy Cartesian step can, and the IK says up
    front whether the pose is reachable at all.
    """
    m = ctx.cfg.motion
    timeout = m.ik_timeout_s
    ctx.ik.set(cx.arm_q(ctx))
    tip = cx.loop(ctx).wbc.arm.tip_frame
    ctx.ik.reach(tip, ctx.arm.chain.joint_names, T_goal, rot_weight=rot_weight, iterations=m.ik_iterations)
    pe, oe = pose_error(ctx.ik.T_base(tip), T_goal)
    if not reached(ctx, pe, oe):
        raise PhaseError(f"{what}: out of reach ({1000 * pe:.0f} mm, {math.degrees(oe):.0f} deg short)")
    q_goal = ctx.ik.positions(ctx.arm.chain.joint_names)
    guard = None
    if (ctx.door_angle or 0.0) > m.guard_open_from and ctx.closing:
        # beside an open door, stop before the arm or the hand would enter the perceived panel
        floor = np.minimum(0.0, panel.panel_gaps(ctx, cx.arm_q(ctx))) - m.guard_slack

        def guard(_t: float) -> None:
            if np.any(panel.panel_gaps(ctx, cx.arm_q(ctx)) < floor):
                ctx.arm.chain.stop()
                raise PhaseError(f"{what}: the way there would enter the open panel; the arm stopped")
    if not drive_to(ctx.arm.chain, ctx.clock, q_goal, timeout=timeout, tolerance=m.joint_tolerance, on_tick=guard):
        # what counts is the hand: a joint a fraction of a degree short may leave it on its goal
        pe, oe = pose_error(cx.loop(ctx).sync(), T_goal)
        if not reached(ctx, pe, oe):
            st = ctx.arm.chain.state()
            err = {n: q_goal[n] - q for n, q in zip(st.names, st.position, strict=True)}
            worst = max(err, key=lambda n: abs(err[n]))
            raise PhaseError(f"{what}: the arm did not get there in {timeout:.0f} s "
                             f"({worst} {math.degrees(err[worst]):+.1f} deg short)")
    cx.tick(ctx)


def reached(ctx: DoorContext, position_error: float, orientation_error: float) -> bool:
    """Whether an IK solution (or the hand) this far from its goal is on it."""
    m = ctx.cfg.motion
    return position_error <= m.reached_m and orientation_error <= m.reached_rad


def follow(ctx: DoorContext, goal: Callable[[float], np.ndarray], duration: float, check: Callable[[], None],
            patient: bool = False, keep_up: float | None = None, max_lag: float | None = None,
            yield_room: float = 0.0, stop: tuple[float, float] | None = None) -> float:
    """Track a moving hand goal (one tick ahead) for ``duration`` s of path time, checking every tick.

    ``patient``: the path's clock runs only while the hand keeps up, so a
    hand that falls behind (a joint at its speed limit, a lever that
    resists) is waited for, never chased at full speed; one that falls
    ``motion.follow_max_lag`` behind stops the move. Otherwise (a lever that its
    own spring returns, the hand only along) the path runs on time.

    ``yield_room`` (rad): the move ends where a joint runs against its
    command toward a limit this near (see ``back_driven``). ``stop`` =
    ``(s, lag)``: from path time ``s`` on, a hand ``lag`` m behind has
    arrived (what it pushes has stopped where it belongs). Returns the path
    time reached.
    """
    loop = cx.loop(ctx)
    m = ctx.cfg.motion
    keep_up = m.follow_keep_up if keep_up is None else keep_up
    max_lag = m.follow_max_lag if max_lag is None else max_lag
    s, t_end = 0.0, ctx.clock.now() + m.follow_wait_share * duration  # path time; a bound on the wait
    against: dict[str, int] = {}  # ticks each joint has run against its command
    while s < duration:
        T_now = loop.sync()
        lag = float(np.linalg.norm(goal(s)[:3, 3] - T_now[:3, 3]))
        if patient and (lag > max_lag or ctx.clock.now() > t_end):
            ctx.arm.chain.stop()
            raise PhaseError(f"the hand fell {1000 * lag:.0f} mm behind its path at {s:.1f} of "
                             f"{duration:.1f} s", retry=True)
        if stop is not None and s >= stop[0] and lag > stop[1]:
            break
        if lag < keep_up or not patient:
            s = min(duration, s + loop.dt)
        res = loop.wbc.step_pose(goal(s), limit_speed=False)
        if not res.ok:
            ctx.arm.chain.stop()
            raise PhaseError(f"the QP refused the move: {res.reason}")
        loop.send(res)
        cx.tick(ctx)
        check()
        if yield_room > 0 and back_driven(ctx, res, against, yield_room):
            break
    ctx.arm.chain.stop()
    return s


def back_driven(ctx: DoorContext, res: ControlResult, against: dict[str, int], room: float) -> str:
    """The joint that has run against its command for ``backdrive.ticks`` ticks in a row, or ``""``.

    Through a held handle, the arm, the lever and the door close a loop: a
    command the loop cannot follow exactly (the perceived lever axis a few
    millimetres off) is fought out between the servos, and the weakest, a
    wrist joint, gives way and runs backward, while the QP, seeing it lag,
    drives the others harder: a wrist roll commanded -1 rad/s ran up to
    +3.5 rad/s and past its limit. Stopping there ends
    the fight; where the move stands is kept.
    """
    st = ctx.arm.chain.state()
    v = dict(zip(st.names, st.velocity, strict=True))
    cmd = dict(zip(res.joint_names, res.velocities, strict=False))
    q = dict(zip(st.names, st.position, strict=True))
    wbc, bd = cx.loop(ctx).wbc, ctx.cfg.backdrive
    hit = ""
    for j in ctx.arm.chain.joint_names:
        c, m = cmd.get(j, 0.0), v.get(j, 0.0)
        lo, hi = wbc.joint_range(j)
        left = (hi - q[j]) if m > 0 else (q[j] - lo)  # to the limit it is driven toward
        if abs(c) > bd.cmd and m * c < 0 and abs(m) > bd.speed and left < room:
            against[j] = against.get(j, 0) + 1
            if against[j] >= bd.ticks and not hit:
                hit = j
        else:
            against[j] = 0
    return hit


def straight_off(ctx: DoorContext, offsets: list[np.ndarray], what: str) -> None:
    """Move the hand by the first offset it can make (``motion.straight_min_share`` of), along a straight line.

    The line is walked in ``motion.straight_step`` waypoints, not left to one
    point-to-point QP move: at the edge of the arm's reach that move wanders,
    and a finger it swung into the open panel knocked a door 4 deg shut. The
    walk ends at the first waypoint the hand cannot reach, and where the arm
    or the fingers would come nearer the panel than the margin (or than they
    start, if they start nearer).
    """
    loop, m = cx.loop(ctx), ctx.cfg.motion
    last = ""
    for off in offsets:
        T0 = loop.sync()
        dist = float(np.linalg.norm(off))
        floor = panel.panel_floor(ctx, panel.panel_gaps(ctx, cx.arm_q(ctx)))

        def guard(floor: np.ndarray = floor) -> str | None:
            near = np.any(panel.panel_gaps(ctx, cx.arm_q(ctx)) < floor)
            return "the arm would come nearer the open panel" if near else None

        n = max(1, math.ceil(dist / m.straight_step))
        # the open hand may turn on the way (a wrist the pull left at its limits could not
        # back off otherwise); the panel guard watches where the fingers go
        with loop.wbc.scoped(orientation_weight=m.retreat_orientation_weight):
            for k in range(1, n + 1):
                goal = T0.copy()
                goal[:3, 3] += off * (k / n)
                rep = loop.move_to(goal, timeout=m.straight_timeout_s, tol_pos=m.straight_tol_m, tol_rot=math.pi,
                                   guard=guard)
                cx.tick(ctx)
                if not rep.ok:
                    last = rep.reason or rep.outcome
                    break
            else:
                return
        made = float((loop.sync()[:3, 3] - T0[:3, 3]) @ off) / max(dist, 1e-9)
        if made >= m.straight_min_share * dist:
            return
    raise PhaseError(f"{what}: {last}")
