"""The open door's panel, as perceived: how near the robot comes to it, and paths that keep clear of it."""

from __future__ import annotations

import math

import numpy as np

from .. import context as cx
from ..context import DoorContext
from ..geometry import DoorGeometry
from . import arms, hand


def panel_gaps(ctx: DoorContext, q: dict[str, float], links: tuple[str, ...] | None = None,
                angle: float | None = None, fist: bool | None = None,
                head: dict[str, float] | None = None, door: DoorGeometry | None = None) -> np.ndarray:
    """How far in front of the open panel (as perceived: hinge, angle, face) the robot at ``q`` is.

    One distance per item: each link's convex hull (the one the QP uses
    against self-collision; the link frame where there is none) and, by
    default, the arm's links then the hand frame and its pre-shaped fingers
    (they reach several centimetres past it; a fist's box corners once the
    hand has closed, and, on its way to rest, how far the grip lies outside
    its grasp region, see ``grip_clearance``). Items beside the panel get +inf.
    ``angle`` defaults to the door's, ``fist`` (the hand's shape) to the hand's now,
    ``head`` (its joints) to where the head is, ``door`` (the perceived door, closed) to ``ctx.door``.
    """
    d, pc = (ctx.door if door is None else door), ctx.cfg.panel
    ang = (ctx.door_angle or 0.0) if angle is None else angle
    fist = (ctx.fist if fist is None else fist) and ctx.arm.grip_spec.fist_box is not None
    S = d.swing(ang, ctx.hinge_radius)
    n, o = S[:3, :3] @ d.normal, S[:3, :3] @ d.axis_point + S[:3, 3]
    hinge = d.hinge_point(ctx.hinge_radius)
    u = S[:3, :3] @ -d.toward_hinge  # along the panel, hinge -> free edge
    wbc = cx.loop(ctx).wbc
    ctx.ik.set({**arms.body_posture(ctx), **(cx.head_q(ctx) if head is None else head), **q})

    def gap(P: np.ndarray) -> float:
        along = (P - hinge) @ u
        on_panel = (along > -pc.behind_hinge) & (along < ctx.hinge_radius + pc.edge)
        g = np.where(on_panel, (P - o) @ n, np.inf)
        return float(np.min(g)) if len(g) else math.inf

    out = []
    for link in (ctx.arm.chain.spec.self_collision_links if links is None else links):
        T = ctx.ik.T_base(link)
        hull = wbc.hull_points(link)
        out.append(gap(hull @ T[:3, :3].T + T[:3, 3] if len(hull) else T[None, :3, 3]))
    if links is None:
        T_tip = ctx.ik.T_base(wbc.arm.tip_frame)
        fingers = (hand.fist_corners(ctx) if fist
                   else np.asarray(ctx.arm.grip_spec.preshape_points, float).reshape(-1, 3))
        out += [gap(P[None]) for P in (T_tip[:3, 3], *(fingers @ T_tip[:3, :3].T + T_tip[:3, 3]))]
        if ctx.off_grip:  # a fist closes on the lever it comes over; open fingers catch on it
            out.append(grip_clearance(ctx, T_tip, d))
    return np.array(out)


def grip_clearance(ctx: DoorContext, T_tip: np.ndarray, door: DoorGeometry | None = None) -> float:
    """How far (m, per axis) the perceived grip lies outside the grasp region of the hand at ``T_tip``.

    A closed hand whose region comes over the grip closes on it again: a
    fist on its way to rest took hold of the lever and dragged the door 9
    deg shut. Negative inside the region.
    """
    d = ctx.door if door is None else door
    if d is None:
        return math.inf
    S = d.swing(ctx.door_angle or 0.0, ctx.hinge_radius)
    g = S[:3, :3] @ d.grip_point(ctx.grasp.fraction) + S[:3, 3]
    p = T_tip[:3, :3].T @ (g - T_tip[:3, 3])
    c = np.asarray(ctx.arm.grip_spec.grasp_region_center, float)
    half = np.asarray(ctx.arm.grip_spec.grasp_region_half_extents, float)
    return float(np.max(np.abs(p - c) - half))


def panel_floor(ctx: DoorContext, g0: np.ndarray, fingers: bool = True) -> np.ndarray:
    """The nearest each item of ``panel_gaps`` may come to the panel, from its gaps ``g0`` at the start.

    The arm links keep the full margin; the hand and fingers, which rest
    close beside a door opened toward the body, the smaller one; an item
    that starts nearer may come no nearer than it starts (less 5 mm).
    """
    pc = ctx.cfg.panel
    nl = len(ctx.arm.chain.spec.self_collision_links)
    margin = np.full(len(g0), pc.finger_margin if fingers else 0.0)
    margin[:nl] = pc.margin if fingers else 0.0
    return np.minimum(margin, g0 - pc.slack)


def path_clear(ctx: DoorContext, q0: dict[str, float], q1: dict[str, float], fingers: bool = True) -> bool:
    """No checked point comes nearer the panel than the margin, or, if it starts nearer, nearer than it starts.

    ``fingers=False`` checks the arm's hulls and the hand frame only, with no
    margin: the last resort when no path keeps the fingers' margin too.
    """
    pc = ctx.cfg.panel
    nl = len(ctx.arm.chain.spec.self_collision_links)
    n_items = nl + 1 if not fingers else None
    floor = panel_floor(ctx, panel_gaps(ctx, q0)[:n_items], fingers)
    # a whole-body joint (the trunk) that moves swings the head and the other arm too: the trunk
    # turning back to rest can bring the head against the panel
    moved = [j for j in cx.loop(ctx).wbc.arm.whole_body_joints if abs(q1[j] - q0[j]) > pc.moved]
    body = tuple(ctx.arm.chain.spec.self_collision_against) if moved else ()
    if body:
        g_body = panel_gaps(ctx, q0, body)
        floor_body = np.minimum(pc.body_margin if fingers else 0.0, g_body - pc.slack)
    # the straight joint-space line is not the QP's, which keeps the arm off the body: check it
    # the same way (from where a short back-off leaves it, a wrist can go through the body on
    # its way to rest), after the panel's, which rules out most candidate lines for less
    samples = pc.samples
    line = [{n: q0[n] + (q1[n] - q0[n]) * k / samples for n in q0} for k in range(1, samples + 1)]
    for q in line:
        if np.any(panel_gaps(ctx, q)[:n_items] < floor):
            return False
        if body and np.any(panel_gaps(ctx, q, body) < floor_body):
            return False
    loop, head = cx.loop(ctx), cx.head_q(ctx)
    try:
        sc_floor = min(pc.self_collision_gap, loop.wbc.self_collision_gap(q0, head) - pc.self_collision_slack)
        return all(loop.wbc.self_collision_gap(q, head) >= sc_floor for q in line)
    finally:
        loop.sync()


def bound_body_joints(ctx: DoorContext, angle: float) -> None:
    """Bound the whole-body joints so the body stays clear of the panel swung to ``angle``.

    A trunk turn that helps the hand along the arc swings the rest of the
    body (the other arm) forward; where that would meet the opening panel,
    the turn is bounded, in the QP and in the IK alike.
    """
    loop = cx.loop(ctx)
    body = tuple(ctx.arm.chain.spec.self_collision_against)
    # the head as the IK model holds it at neutral, not where the look posture turned it: with
    # the head's true pose this bound cost 3 of 55 opened doors their pull (measured)
    q = {**cx.arm_q(ctx), **{j: 0.0 for j in (ctx.head.joint_names if ctx.head else ())}}
    base = panel_gaps(ctx, q, body, angle)
    # guard the links that are clear of the panel now; one already near it (a hip beside the
    # hinge) would lock the trunk for nothing
    margin, step = ctx.cfg.panel.body_margin, ctx.cfg.panel.body_step
    guarded = tuple(link for link, g in zip(body, base, strict=True) if g >= margin)
    if not guarded:
        return
    for j in loop.wbc.arm.whole_body_joints:
        lo, hi = loop.wbc.joint_range(j)
        t0 = min(hi, max(lo, q[j]))

        def gap(t: float, j: str = j) -> float:
            return float(np.min(panel_gaps(ctx, {**q, j: t}, guarded, angle)))

        a = b = t0
        while a - step >= lo and gap(a - step) >= margin:
            a -= step
        while b + step <= hi and gap(b + step) >= margin:
            b += step
        if a > lo or b < hi:
            loop.wbc.bound_joint(j, a, b)
            ctx.ik.bounds[j] = (a, b)
