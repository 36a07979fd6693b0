"""Ways through joint space that keep clear of the open panel: to rest, to a goal, and off the door."""

from __future__ import annotations

import numpy as np

from romeo_sdk.control.posture import drive_to
from romeo_sdk.geometry import pose_error

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from . import arms, hand, moves, panel, sense


def to_rest(ctx: DoorContext) -> None:
    """Back to rest without sweeping through the open panel.

    The joint-space move to rest is checked against the perceived panel,
    straight or through one of the configurations the app knows to be
    good (the profile's ready postures, the plan's). Where the pre-shaped
    fingers would sweep the panel on every way, the hand closes to a fist
    first (its curled fingers reach less far). If every way would
    still cross it, the hand first goes straight down, then straight away
    from the panel, and the check is repeated from there.
    """
    rc = ctx.cfg.retract
    rest = arms.posture(ctx, "rest")
    tip = cx.loop(ctx).wbc.arm.tip_frame
    way = [rest]
    for leg in range(rc.legs):
        found = route(ctx, cx.arm_q(ctx), rest)
        if found is None and not ctx.fist and ctx.arm.grip_spec.fist_box is not None \
                and panel.grip_clearance(ctx, cx.loop(ctx).sync()) >= rc.fist_grip_clear:
            # the pre-shaped fingers would sweep the panel: the fist reaches less far
            hand.close_fist(ctx, wait=True, off_grip=True)
            found = route(ctx, cx.arm_q(ctx), rest)
        if found is not None:
            way = found
            break
        T = cx.loop(ctx).sync()
        n = ctx.door.swing(ctx.door_angle or 0.0, ctx.hinge_radius)[:3, :3] @ ctx.door.normal
        ctx.ik.set(rest)
        p_rest = ctx.ik.T_base(tip)[:3, 3]
        if leg == 0:
            off = np.array([0.0, 0.0, min(0.0, p_rest[2] + rc.rest_approach_height - T[2, 3])])
        else:
            off = n * rc.clear_back
        try:
            moves.straight_off(ctx, [off, rc.fallback_share * off], "clearing the panel")
        except PhaseError:
            pass
    else:
        found = route(ctx, cx.arm_q(ctx), rest, fingers=False)
        if found is None and head_level(ctx):
            found = route(ctx, cx.arm_q(ctx), rest, fingers=False)
        if found is None:
            raise PhaseError("no way back to rest that clears the open door; the arm holds here")
        way = found
    for q_to in way:
        if not drive_to(ctx.arm.chain, ctx.clock, q_to, timeout=rc.rest_timeout_s, tolerance=rc.rest_tolerance,
                        straight=True):
            raise PhaseError("the arm did not get back to rest")


def route(ctx: DoorContext, q: dict[str, float], goal: dict[str, float], fingers: bool = True
           ) -> list[dict[str, float]] | None:
    """Joint-space waypoints from ``q`` to ``goal`` clear of the panel (see ``panel.path_clear``).

    Straight, or via one known configuration; with ``fingers=False`` (the
    last resort), via a random one too.
    """
    if panel.path_clear(ctx, q, goal, fingers=fingers):
        return [goal]
    vias = [arms.posture(ctx, "ready"), *({**arms.posture(ctx, "ready"), **q} for q in arms.seed_postures(ctx))]
    for via in [*vias, *reversed(ctx.q_plan or [])]:
        if panel.path_clear(ctx, q, via, fingers=fingers) and panel.path_clear(ctx, via, goal, fingers=fingers):
            return [via, goal]
    return None if fingers else random_via(ctx, q, goal)


def random_via(ctx: DoorContext, q: dict[str, float], goal: dict[str, float]) -> list[dict[str, float]] | None:
    """Two straight legs through a random configuration near the line from ``q`` to ``goal``.

    Where the pull left the arm in a configuration none of the known ones
    leads out of (the wrist at the elbow yaw's limit, and the straight way
    to rest through the body). Seeded, and bounded in tries.
    """
    cfg = ctx.cfg
    rng = np.random.default_rng(cfg.retract.via_seed)
    limits = ctx.ik.limits(list(q))
    for _ in range(cfg.retract.via_tries):
        t = rng.uniform(*cfg.retract.via_span)
        via = {}
        for n in q:
            lo, hi = limits[n]
            v = q[n] + t * (goal[n] - q[n]) + rng.normal(0.0, cfg.retract.via_spread)
            via[n] = float(min(hi - cfg.plan.margin, max(lo + cfg.plan.margin, v)))
        if panel.path_clear(ctx, q, via, fingers=False) and panel.path_clear(ctx, via, goal, fingers=False):
            return [via, goal]
    return None


def head_level(ctx: DoorContext) -> bool:
    """Level the head (as at rest) where that keeps it clear of the panel; whether it moved.

    The trunk turning back to rest carries the head along: turned down
    toward the door, it can come within a centimetre or two of the open
    panel, with no way back to rest clear of it.
    """
    if ctx.head is None or ctx.door_angle is None:
        return False
    rest = ctx.robot.profile.postures.get("rest", {})
    level = {j: rest.get(j, 0.0) for j in ctx.head.joint_names}
    now = cx.head_q(ctx)
    if max(abs(level[j] - now[j]) for j in level) < ctx.cfg.look.tolerance:
        return False
    body, arm = tuple(ctx.arm.chain.spec.self_collision_against), cx.arm_q(ctx)
    floor = np.minimum(ctx.cfg.panel.body_margin, panel.panel_gaps(ctx, arm, body) - ctx.cfg.panel.slack)
    steps = ctx.cfg.retract.head_level_steps
    for k in range(1, steps + 1):
        head = {j: now[j] + (level[j] - now[j]) * k / steps for j in level}
        if np.any(panel.panel_gaps(ctx, arm, body, head=head) < floor):
            return False
    try:
        sense.head_to(ctx, level)
    except PhaseError:
        return False
    return True


def back_off(ctx: DoorContext) -> None:
    """Hand off the door with kinematics only, in a straight line: away from the panel, or down.

    After a pull the hand is close to the body, where "straight back" may be
    out of reach; dropping below the handle is then the way out (and the way
    to rest).
    """
    n = ctx.door.normal
    if ctx.door_angle:
        n = ctx.door.swing(ctx.door_angle, ctx.hinge_radius)[:3, :3] @ n
    T = cx.loop(ctx).sync()
    rc = ctx.cfg.retract
    palm = -T[:3, 1] * rc.palm_back
    up = ctx.door.up
    lines = [palm + n * rc.back + up * rc.up] + [palm * s + n * away + up * rise for s, away, rise in rc.down_lines]
    try:
        moves.straight_off(ctx, lines, "backing the hand off the door")
    except PhaseError as e:
        # a wrist the pull left at its limits may stop short of every line, yet with the hand off
        # the lever (a few centimetres off the grip, at the elbow yaw's limit); the way to rest
        # is then planned from here, checked to keep off the grip as well as the panel
        clear = panel.grip_clearance(ctx, cx.loop(ctx).sync())
        if clear < rc.grip_clear:
            raise
        ctx.off_grip = True
        cx.event(ctx, "retract", "note", f"{e.reason}; the hand is {100 * clear:.1f} cm off the grip, "
                    f"and goes to rest from here")


def let_go(ctx: DoorContext) -> None:
    """Open the hand (to the pre-shape, see release) and lift it off the grip before a retry."""
    ctx.arm.chain.stop()
    hand.open_hand(ctx, ctx.arm.grip_spec.preshape_aperture)
    ctx.clock.sleep(ctx.cfg.retract.let_go_s)
    try:
        back_off(ctx)
    except PhaseError:
        pass


def drive_clear(ctx: DoorContext, q_goal: dict[str, float], what: str) -> None:
    """To ``q_goal`` in joint space by a way that keeps the margins from the open panel, if one is found.

    The way is straight, or through one known configuration, or it comes
    at the panel head-on: first to the hand held 10-20 cm further from the
    panel (an IK solution next to ``q_goal``), then straight in.
    """
    rc = ctx.cfg.retract
    n = ctx.door.swing(ctx.door_angle or 0.0, ctx.hinge_radius)[:3, :3] @ ctx.door.normal
    way = route(ctx, cx.arm_q(ctx), q_goal)
    if way is None and float(np.min(panel.panel_gaps(ctx, cx.arm_q(ctx)))) < rc.near_panel:
        # the hand at rest can lie within a few centimetres of a door opened toward the body,
        # so that any way up and forward starts toward the panel: first straight away from it
        for away, rise in rc.away_lines:
            off = n * away + ctx.door.up * rise
            try:
                moves.straight_off(ctx, [off, rc.fallback_share * off], "away from the open panel")
            except PhaseError:
                pass
            way = route(ctx, cx.arm_q(ctx), q_goal)
            if way is not None:
                break
    q_now = cx.arm_q(ctx)
    if way is None:
        way = _head_on(ctx, q_now, q_goal, n)
    if way is None:
        return  # no way keeps the margins: the IK's own way follows, guarded (see moves.ik_move)
    for q in way:
        drive_to(ctx.arm.chain, ctx.clock, q, timeout=rc.way_timeout_s, tolerance=rc.way_tolerance, straight=True)
        cx.tick(ctx)


def _head_on(ctx: DoorContext, q_now: dict[str, float], q_goal: dict[str, float], n: np.ndarray
             ) -> list[dict[str, float]] | None:
    """A way to ``q_goal`` that comes at the panel head-on: to the hand held further from it, then straight in."""
    rc = ctx.cfg.retract
    tip = cx.loop(ctx).wbc.arm.tip_frame
    ctx.ik.set(q_goal)
    T_goal = ctx.ik.T_base(tip)
    for back in rc.come_backs:
        T_far = T_goal.copy()
        T_far[:3, 3] += n * back
        ctx.ik.set(q_goal)
        ctx.ik.reach(tip, ctx.arm.chain.joint_names, T_far, rot_weight=1.0, iterations=rc.come_back_iterations)
        pe, oe = pose_error(ctx.ik.T_base(tip), T_far)
        if pe > rc.come_back_tol_m or oe > rc.come_back_tol_rad:
            continue
        q_far = ctx.ik.positions(ctx.arm.chain.joint_names)
        to_far = route(ctx, q_now, q_far) if panel.path_clear(ctx, q_far, q_goal) else None
        if to_far is not None:
            return [*to_far, q_goal]
    return None
