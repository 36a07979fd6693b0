"""Planning by IK before anything moves: the hand's orientation on the grip, and how far the arm follows the arc."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from romeo_sdk.geometry import pose_error

from .. import context as cx
from ..context import DoorContext
from ..episode import PhaseError
from ..geometry import DoorGeometry
from . import arms, moves


@dataclass(frozen=True)
class _Task:
    """What the plan's IK walks: the poses from pre-grasp to the end of the arc."""

    arc: tuple[float, ...]  # door angles along the swing
    turn: bool  # whether the lever is turned (opening) or not (closing)
    back: float  # m from "over the handle" to the pre-grasp
    turn_angles: tuple[float, ...]  # the full turn, then shorter ones

    @property
    def n_poses(self) -> int:
        return 3 + int(self.turn) + len(self.arc)


def plan(ctx: DoorContext, arc: tuple[float, ...] | None = None, turn: bool = True, back: float | None = None) -> str:
    """Choose the hand's orientation on the grip so that grasp, turn and pull are all reachable.

    For each candidate (tilt about the grip, yaw about the palm normal) the
    IK walks the whole task in order: pre-grasp, over, grasp, the turned
    lever, the door swung along the arc (the hinge distance guessed). The
    candidate that gets furthest, then with the smallest error, wins; its
    joint solutions seed the arm's approach and the QP's posture.
    """
    cfg = ctx.cfg
    task = _Task(cfg.plan.arc if arc is None else arc, turn, cfg.approach.pregrasp_back if back is None else back,
                 (cfg.turn.angle, *cfg.plan.short_turns))
    best, family_of_best = None, 0
    for family, seed, frac, depth, gap, tilt, yaw in _candidates(ctx):
        if family and family_of_best == 0 and best is not None and best[0][0] == task.n_poses:
            break  # the usual hand reaches the whole task (if with a shorter turn): keep it
        # the grip may sit further out along the fingers and from the palm, within the grasp region
        half = np.asarray(ctx.arm.grip_spec.grasp_region_half_extents, float)
        c = np.asarray(ctx.arm.grip_spec.grasp_region_center, float) + np.array(
            [min(depth, half[0] * cfg.plan.region_share), min(gap, half[1] * cfg.plan.region_share), 0.0])
        poses = _task_poses(ctx, task, frac, c, tilt, yaw)
        if poses is None:
            continue
        sols, reached, worst, turned = _walk(ctx, task, seed, poses)
        key = (reached, turned, -worst)
        if best is None or key > best[0]:
            best, family_of_best = (key, frac, c, tilt, yaw, sols), family
        if reached == task.n_poses and turned == (cfg.turn.angle if turn else 0.0):
            break
    return _adopt(ctx, task, best)


def _candidates(ctx: DoorContext):
    """(family, seed, grip fraction, finger depth, palm gap, tilt, yaw): the usual hand (fingers into the
    door) from every seed first, then the hand turned over."""
    p, ys = ctx.cfg.plan, ctx.arm.yaw_sign
    start = {**cx.arm_q(ctx), **arms.posture(ctx, "ready")}
    seeds = [start] + [{**start, **q} for q in arms.seed_postures(ctx)]
    families = [((0.0,), p.tilts, tuple(ys * y for y in p.yaws)),
                (p.flipped_palm_gaps, p.flipped_tilts, tuple(ys * y for y in p.flipped_yaws))]
    return ((k, seed, frac, depth, gap, tilt, yaw) for k, (gaps, tilts, yaws) in enumerate(families)
            for seed, frac, depth, gap, tilt, yaw in itertools.product(
                seeds, p.grip_fractions, p.finger_depths, gaps, tilts, yaws))


def _task_poses(ctx: DoorContext, task: _Task, frac: float, c: np.ndarray, tilt: float, yaw: float
                ) -> list[list[np.ndarray]] | None:
    """The hand's poses over the task for one candidate (each a list of options), or ``None`` where the
    open hand would not fit between the grip and the door."""
    cfg, d = ctx.cfg, ctx.handle
    T_g = d.grasp_pose(frac, tilt, c, yaw)
    T_over = DoorGeometry.offset_pose(T_g, palm_out=cfg.approach.over_height)
    if min(clearance(ctx, T_over), clearance(ctx, T_g)) < cfg.plan.finger_clearance:
        return None
    T_pre = DoorGeometry.offset_pose(T_over, toward=d.normal, distance=task.back)
    # the turned lever: the full turn, else the largest shorter one in reach (a lever that
    # unlatches early still opens; one that needs more tells at the tug)
    turns = [[d.turn(a) @ T_g for a in task.turn_angles]] if task.turn else []
    # the pull holds the lever back at rest once the latch is clear (see skills.swing)
    return [[T_pre], [T_over], [T_g], *turns, *[[d.swing(a, ctx.hinge_radius) @ T_g] for a in task.arc]]


def _walk(ctx: DoorContext, task: _Task, seed: dict[str, float], poses: list[list[np.ndarray]]
          ) -> tuple[list[dict[str, float]], int, float, float]:
    """The IK over ``poses`` in order from ``seed``: (solutions, poses reached, worst error, turn made)."""
    ik, tip, joints = ctx.ik, cx.loop(ctx).wbc.arm.tip_frame, ctx.arm.chain.joint_names
    p = ctx.cfg.plan
    ik.set(seed)
    sols, reached, worst, turned = [], 0, 0.0, 0.0
    for options in poses:
        for k, T in enumerate(options):
            if k:  # a shorter turn starts again from the grasp
                ik.set(sols[-1])
            ik.reach(tip, joints, T, rot_weight=1.0, iterations=p.iterations)
            pe, oe = pose_error(ik.T_base(tip), T)
            if moves.reached(ctx, pe, oe):
                break
        else:
            break
        if len(options) > 1:
            turned = task.turn_angles[k]
        sols.append(ik.positions(joints))
        reached += 1
        worst = max(worst, pe + p.error_rad_weight * oe)
    return sols, reached, worst, turned


def _adopt(ctx: DoorContext, task: _Task, best) -> str:
    """The winning candidate becomes the episode's grasp and plan; one that does not reach enough is refused."""
    if best is None:
        raise PhaseError(f"the open hand cannot fit between the grip and the door "
                         f"(stand-off {100 * ctx.handle.standoff:.1f} cm) in any planned orientation")
    (reached, turned, _), ctx.grasp.fraction, ctx.grasp.center, ctx.grasp.tilt, ctx.grasp.yaw, sols = best
    if task.turn:
        ctx.turn_plan = turned or ctx.cfg.turn.angle
    if reached < 3:
        raise PhaseError(f"no hand orientation reaches the grip (best: {reached} of the first poses)")
    if task.turn and reached == 3:
        # never grasp a lever the arm cannot turn: the QP would swing the arm through another
        # configuration while the hand holds the handle, and the turn would fail anyway
        raise PhaseError(f"the grip is in reach but no planned orientation can turn the lever "
                         f"(not even {math.degrees(min(task.turn_angles)):.0f} deg)")
    ctx.q_plan = sols
    short = (f", the lever turned {math.degrees(ctx.turn_plan):.0f} deg (the full turn is out of reach)"
             if task.turn and turned and ctx.turn_plan < ctx.cfg.turn.angle else "")
    return (f"grip at {ctx.grasp.fraction:.2f} of the lever, {100 * ctx.grasp.center[0]:.1f} cm along the "
            f"fingers, hand tilt {math.degrees(ctx.grasp.tilt):.0f} deg, "
            f"yaw {math.degrees(ctx.grasp.yaw):.0f} deg: {reached} of {task.n_poses} task poses reachable{short}")


def clearance(ctx: DoorContext, T_tip: np.ndarray) -> float:
    """Smallest distance of the pre-shaped hand in front of the face of the door the hand works on at ``T_tip``."""
    pts = np.asarray(ctx.arm.grip_spec.preshape_points, float).reshape(-1, 3)
    if len(pts) == 0:
        return math.inf
    P = pts @ T_tip[:3, :3].T + T_tip[:3, 3]
    return float(np.min((P - ctx.handle.axis_point) @ ctx.handle.normal))


def grasp_pose(ctx: DoorContext, door: DoorGeometry, tilt: float | None = None, yaw: float | None = None) -> np.ndarray:
    tilt = ctx.grasp.tilt if tilt is None else tilt
    yaw = ctx.grasp.yaw if yaw is None else yaw
    return door.grasp_pose(ctx.grasp.fraction, tilt, ctx.grasp.center, yaw)


def over_pose(ctx: DoorContext, door: DoorGeometry) -> np.ndarray:
    return DoorGeometry.offset_pose(grasp_pose(ctx, door), palm_out=ctx.cfg.approach.over_height)


def pregrasp_pose(ctx: DoorContext, door: DoorGeometry, back: float | None = None) -> np.ndarray:
    back = ctx.cfg.approach.pregrasp_back if back is None else back
    return DoorGeometry.offset_pose(over_pose(ctx, door), toward=door.normal, distance=back)


def posture_toward(ctx: DoorContext, T_goal: np.ndarray) -> None:
    """Let the IK's configuration for ``T_goal`` draw the QP (see ``set_posture_weight``)."""
    loop = cx.loop(ctx)
    ctx.ik.set(cx.arm_q(ctx))
    ctx.ik.reach(loop.wbc.arm.tip_frame, ctx.arm.chain.joint_names, T_goal, rot_weight=1.0,
                 iterations=ctx.cfg.plan.toward_iterations)
    loop.wbc.reset_posture(ctx.ik.positions(ctx.arm.chain.joint_names))
    loop.wbc.set_posture_weight(ctx.cfg.plan.arc_posture_weight)


def posture_for_arc(ctx: DoorContext, delta: float) -> float:
    """Plan (IK) the held hand swung by up to ``delta`` more; that configuration draws the QP.

    The walk goes in steps of ``plan.arc_step``; a step the IK does not reach
    is halved, ``plan.arc_halvings`` times, before the walk stops (the edge of
    the reach lies within it). Returns how much of ``delta`` it reaches: what the arm
    can follow of the arc.
    """
    loop, p = cx.loop(ctx), ctx.cfg.plan
    T_now = loop.sync()
    now = cx.arm_q(ctx)
    tip = loop.wbc.arm.tip_frame
    joints = ctx.arm.chain.joint_names
    steps = max(1, math.ceil(abs(delta) / p.arc_step))
    best, q_ref = -1.0, now
    # walk the arc from where the arm is; if that stalls short, from the plan's end-of-arc
    # configuration too (the walk from a wrist that the lever's turn left at an odd angle can
    # stall in a local minimum the planned configuration is clear of)
    for seed in [now, *ctx.q_plan[-1:]]:
        ctx.ik.set(seed)
        q, done, step = now, 0.0, delta / steps
        while abs(done) < abs(delta) - 1e-9 and abs(step) > abs(delta) / steps / 2**p.arc_halvings - 1e-12:
            q_last = ctx.ik.positions(joints)
            T = ctx.door.swing(done + step, ctx.hinge_radius) @ T_now
            ctx.ik.reach(tip, joints, T, rot_weight=1.0, iterations=p.arc_iterations)
            pe, oe = pose_error(ctx.ik.T_base(tip), T)
            if moves.reached(ctx, pe, oe):
                done, q = done + step, ctx.ik.positions(joints)
            else:
                ctx.ik.set(q_last)
                step /= 2
        if abs(done) > best + 1e-6:
            best, q_ref = abs(done), q
        if abs(done) >= abs(delta) - 1e-9:
            break
    loop.wbc.reset_posture(q_ref)
    loop.wbc.set_posture_weight(p.arc_posture_weight)
    return best
