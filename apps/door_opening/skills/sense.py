"""What the camera says: frames, the handle found, the door's angle (and the held hand's word on it), the head."""

from __future__ import annotations

import math

import numpy as np

from romeo_sdk.parts.camera import T_frame_optical

from .. import context as cx
from ..context import DoorContext
from ..door_meter import DoorAngleMeter, DoorReading
from ..episode import PhaseError
from ..geometry import DoorGeometry
from . import arms, panel


def read_frame(ctx: DoorContext, resolution: str | None = None):
    """A camera frame at ``resolution`` (the localizer's by default)."""
    ctx.camera.set_resolution(resolution or ctx.cfg.localize.resolution)
    return ctx.camera.read()


def read_door(ctx: DoorContext, meter: DoorAngleMeter, expect: float | None = None) -> float:
    return reading(ctx, meter, expect).angle


def reading(ctx: DoorContext, meter: DoorAngleMeter, expect: float | None = None) -> DoorReading:
    """The panel's reading, tried ``meter.tries`` times; out of sight raises ``PhaseError``."""
    for _ in range(ctx.cfg.meter.tries):
        r = meter.read(read_frame(ctx, ctx.cfg.meter.resolution), expect)
        if r.ok:
            log_door(ctx, r.angle)
            ctx.door_angle = r.angle
            return r
        ctx.clock.sleep(ctx.cfg.meter.retry_s)
    raise PhaseError(f"the door panel is out of sight: {r.reason}")


def read_held(ctx: DoorContext, meter: DoorAngleMeter, held: float) -> float:
    """The door's angle where the panel and the held hand (``held``) may disagree.

    The trunk turn that helps the pull turns the camera too, and by the end
    of the pull it may see mostly floor, where the meter reads the door
    frame's edge or a stray line. A reading that disagrees is taken again
    with the camera aimed at the panel. A panel seen well wins (the hand's
    reference can be off by a few degrees); one still barely seen, on fewer
    than ``meter.trust_inliers`` points, or not seen at all, gives way to the
    hand (which holds the door through the grasp, and whose grip is checked
    every tick).
    """
    cfg = ctx.cfg
    try:
        r = reading(ctx, meter, held)
    except PhaseError as e:  # out of sight: as barely seen
        r = DoorReading(False, reason=e.reason)
    if not r.ok or abs(r.angle - held) > cfg.meter.doubt:
        d = ctx.door
        S = d.swing(held, ctx.hinge_radius)
        beside = d.axis_point + d.toward_hinge * float(np.mean(meter.config.u_range))
        try:
            look_at(ctx, S[:3, :3] @ beside + S[:3, 3])
            r = reading(ctx, meter, held)
        except PhaseError:
            pass
    if not r.ok or (abs(r.angle - held) > cfg.meter.doubt and r.inliers < cfg.meter.trust_inliers):
        seen = (f"barely seen ({r.inliers} points), read {math.degrees(r.angle):.1f} deg" if r.ok
                else f"out of sight ({r.reason})")
        cx.event(ctx, ctx.phase, "note", f"the panel {seen}; the held hand's {math.degrees(held):.1f} deg is taken")
        ctx.door_angle = held
        return held
    return r.angle


def log_tf(ctx: DoorContext, child: str, T: np.ndarray) -> None:
    events = ctx.robot.events
    events.log_transform("base_link", child, T, ctx.clock.now())
    if child == "handle_estimate" and ctx.door is not None:
        events.log_handle_marker(T, ctx.door.length, ctx.clock.now())


def log_door(ctx: DoorContext, angle: float) -> None:
    """The perceived door plane (on the panel at the handle's axis, z its normal), as it swings."""
    if ctx.door is not None:
        log_tf(ctx, "door_plane", ctx.door.swing(angle, ctx.hinge_radius) @ ctx.door.T_base_handle)


def look(ctx: DoorContext, pan: float, arm: str | None = None) -> str:
    """Head to the look posture of ``arm`` (the one in use), panned by ``pan`` rad on its first joint."""
    if ctx.head is None:
        return "no head: the camera looks where it is mounted"
    post = arms.named_posture(ctx, "look_door", arm) or {}
    targets = {j: v for j, v in post.items() if j in ctx.head.joint_names}
    first = ctx.head.joint_names[0]
    targets[first] = targets.get(first, 0.0) + pan
    return head_to(ctx, targets)


def look_at(ctx: DoorContext, target: np.ndarray) -> str:
    """Head turned so the camera's optical axis points at ``target`` (base frame).

    The trunk turn that helped the pull also turned the camera; back at
    rest, the look posture alone may no longer show the swung panel.
    """
    if ctx.head is None:
        return "no head: the camera looks where it is mounted"
    cam = next(iter(ctx.robot.profile.cameras.values()))
    ctx.ik.set({**cx.arm_q(ctx), **cx.head_q(ctx)})
    aimed = next(iter(ctx.robot.profile.heads.values())).aim_joints
    ctx.ik.aim(cam.frame, T_frame_optical(cam), aimed, np.asarray(target, float))
    q_head = ctx.ik.positions(aimed)
    if ctx.door_angle:
        # the head turned toward a door opened toward the robot must not meet its panel
        body = tuple(ctx.arm.chain.spec.self_collision_against)
        arm = cx.arm_q(ctx)
        now = panel.panel_gaps(ctx, arm, body)
        there = panel.panel_gaps(ctx, {**arm, **q_head}, body)
        if np.any(there < np.minimum(ctx.cfg.panel.body_margin, now - ctx.cfg.panel.slack)):
            raise PhaseError("turning the head to the panel would bring it against the panel")
    return head_to(ctx, q_head)


def head_to(ctx: DoorContext, targets: dict[str, float]) -> str:
    """The head to ``targets``, waited for; raises where it does not get there in ``look.settle_s``."""
    lk = ctx.cfg.look
    q_set = ctx.head.set_targets(targets, speed=lk.speed)
    names = list(ctx.head.joint_names)
    goal = np.asarray(q_set, float)  # as the safety layer clamped it
    t0 = ctx.clock.now()
    while True:
        q = ctx.head.state().position
        err = float(np.max(np.abs(q - goal)))
        if err < lk.tolerance:
            return f"head within {math.degrees(err):.1f} deg of {names[0]} {goal[0]:+.2f} rad"
        if ctx.clock.now() - t0 > lk.settle_s:
            raise PhaseError(f"the head did not reach its target ({math.degrees(err):.1f} deg off)")
        ctx.clock.sleep(lk.poll_s)
        cx.tick(ctx)


def localize_here(ctx: DoorContext, reasons: list[str]) -> str | None:
    """The handle where ``localize.frames`` frames in a row agree (``ctx.door``), or ``None``; each
    frame's failure reason goes to ``reasons``."""
    lc = ctx.cfg.localize
    ctx.localizer.reset()
    last, agree = None, 0
    for _ in range(lc.max_frames):
        frame = read_frame(ctx)
        est = ctx.localizer.localize(frame)
        ctx.clock.sleep(lc.period_s)
        cx.tick(ctx)
        if not est.ok or est.confidence < lc.min_confidence:
            reasons.append(reason_kind(est.reason or est.status.value))
            agree, last = 0, None
            continue
        T = frame.T_base_camera @ est.T_camera_handle
        near = last is not None and np.linalg.norm(T[:3, 3] - last[:3, 3]) < lc.agree_m
        agree = agree + 1 if near else 1
        last = T
        if agree >= lc.frames:
            up = np.array([0.0, 0.0, 1.0])
            ctx.door = DoorGeometry(T, float(est.length), float(est.standoff), up)
            log_tf(ctx, "handle_estimate", T)
            return est.summary(timing=False)
    return None


def reason_kind(reason: str) -> str:
    """A localizer reason without its numbers, so the most frequent one can be reported."""
    import re

    return re.sub(r"[-+]?\d+(\.\d+)?", "#", reason)
