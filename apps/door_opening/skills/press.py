"""Closing by pressing: where the open door's handle is out of reach, the fist presses the panel shut."""

from __future__ import annotations

import itertools
import math

import numpy as np

from romeo_sdk.geometry import make_T, pose_error

from .. import context as cx
from ..context import DoorContext
from ..door_meter import DoorAngleMeter
from ..episode import PhaseError
from . import arms, hand, moves, sense, ways


def can_press(ctx: DoorContext) -> bool:
    return bool(ctx.cfg.press.points) and ctx.arm.grip_spec.fist_box is not None


def press_pose(ctx: DoorContext, angle: float, depth: float) -> np.ndarray:
    """Tip pose with the fist's foremost point ``depth`` m inside the panel swung to ``angle``."""
    R, P, front = ctx.press
    d = ctx.door
    return d.swing(angle, ctx.hinge_radius) @ make_T(R, P + d.normal * (front - depth))


def plan_press(ctx: DoorContext, angle: float) -> str:
    """A panel point and hand orientation from which the fist reaches the open panel and follows it shut.

    Like the grasp plan, each candidate is an IK walk over the whole task:
    off the panel, on it, half way shut, shut. The handle itself is not
    needed, so the point can sit nearer the hinge, where the open panel
    has come less far toward the body.
    """
    cfg, d = ctx.cfg, ctx.door
    corners = hand.fist_corners(ctx)
    tip, joints = cx.loop(ctx).wbc.arm.tip_frame, ctx.arm.chain.joint_names
    start = {**cx.arm_q(ctx), **arms.posture(ctx, "ready")}
    seeds = [start] + [{**start, **q} for q in arms.seed_postures(ctx)]
    up = d.door_up()
    best = None
    yaws = tuple(ctx.arm.yaw_sign * y for y in cfg.press.yaws)
    for (u, h), tilt, yaw, seed in itertools.product(cfg.press.points, cfg.press.tilts, yaws, seeds):
        R = d.grasp_pose(0.0, tilt, np.zeros(3), yaw)[:3, :3]
        P = d.axis_point + d.toward_hinge * u + up * h
        front = float(np.max(corners @ R.T @ -d.normal))  # the fist's reach past the tip, into the door
        ctx.press = (R, P, front)
        # off the panel, on it, half way shut, shut
        poses = [press_pose(ctx, angle, -cfg.press.back), press_pose(ctx, angle, 0.0),
                 press_pose(ctx, 0.5 * angle, cfg.press.depth), press_pose(ctx, 0.0, cfg.press.depth)]
        ctx.ik.set(seed)
        sols = []
        for T in poses:
            ctx.ik.reach(tip, joints, T, rot_weight=1.0, iterations=cfg.press.iterations)
            pe, oe = pose_error(ctx.ik.T_base(tip), T)
            if not moves.reached(ctx, pe, oe):
                break
            sols.append(ctx.ik.positions(joints))
        if best is None or len(sols) > len(best[0]):
            best = (sols, (R, P, front), (u, h, tilt, yaw))
        if len(sols) == len(poses):
            break
    sols, ctx.press, (u, h, tilt, yaw) = best
    if len(sols) < 4:
        ctx.press = None
        raise PhaseError(f"the fist cannot press the open panel shut either (best: {len(sols)} of 4 poses)")
    ctx.q_press = sols
    return (f"the fist presses the panel {100 * u:.0f} cm toward the hinge, {100 * abs(h):.0f} cm "
            f"{'below' if h < 0 else 'above'} the handle (tilt {math.degrees(tilt):.0f} deg, "
            f"yaw {math.degrees(yaw):.0f} deg)")


def approach_press(ctx: DoorContext, angle: float) -> str:
    """The press planned, the hand closed to a fist, and the fist to its start off the panel."""
    planned = plan_press(ctx, angle)
    hand.close_fist(ctx, wait=True)  # nothing of the hand reaches further toward the panel
    ways.drive_clear(ctx, ctx.q_press[0], "the fist off the open panel")
    moves.ik_move(ctx, press_pose(ctx, angle, -ctx.cfg.press.back), "the fist off the open panel")
    return planned


def _along(ctx: DoorContext, angle: float) -> np.ndarray:
    """The press path's pose at ``angle``: ``press.depth`` inside the panel, easing out to its face at shut.

    A path that stays inside the panel to the end pushes on after the bolt
    has caught the door: the servos then press the fist into a panel that no
    longer gives, and the weakest wrist joint is forced back past its limit.
    """
    pc = ctx.cfg.press
    return press_pose(ctx, angle, pc.depth * min(1.0, max(0.0, angle) / pc.ease))


def press_shut(ctx: DoorContext) -> str:
    """The fist onto the panel, then along its arc until the door is shut (the bolt snaps in by itself).

    The path runs only while the fist keeps up with it, so a panel that
    does not give (a door blocked behind) stops the press; it never shoves.
    """
    cfg, pc = ctx.cfg, ctx.cfg.press
    a0 = ctx.door_angle or 0.0
    T_off, T_on = press_pose(ctx, a0, -pc.back), press_pose(ctx, a0, 0.0)

    def onto(s: float, T: float = pc.back / pc.onto_speed) -> np.ndarray:
        G = T_on.copy()
        G[:3, 3] = T_off[:3, 3] + (T_on[:3, 3] - T_off[:3, 3]) * min(1.0, s / T)
        return G

    def nothing() -> None:
        return None

    moves.follow(ctx, onto, pc.back / pc.onto_speed, nothing, patient=True)
    duration = max(a0, pc.min_angle) / pc.speed
    # in the path's last ``ease`` rad, a fist that falls behind has met the shut door on its bolt
    ending = (duration * max(0.0, 1.0 - pc.ease / max(a0, pc.min_angle)), pc.end_lag)
    stopped = ""
    try:
        moves.follow(ctx, lambda s: _along(ctx, a0 * (1.0 - min(1.0, s / duration))),
                     duration, nothing, patient=True, keep_up=pc.keep_up, max_lag=pc.max_lag, stop=ending)
    except PhaseError as e:  # the door stopped the fist: shut (on its frame), or blocked
        stopped = e.reason
    ctx.arm.chain.stop()
    ctx.clock.sleep(cfg.pull.settle_s)
    angle = sense.read_door(ctx, DoorAngleMeter(ctx.door))
    if angle > cfg.close.shut:
        raise PhaseError(f"the door stopped at {math.degrees(angle):.1f} deg under the fist"
                         + (f" ({stopped})" if stopped else ""))
    return f"door at {math.degrees(angle):.1f} deg, pressed shut" + (f" (the fist then held: {stopped})"
                                                                      if stopped else "")
