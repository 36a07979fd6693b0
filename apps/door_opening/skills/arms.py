"""Which arm the episode uses, and the postures it names for it."""

from __future__ import annotations

import numpy as np

from romeo_sdk.errors import RomeoError

from ..context import ArmInUse, DoorContext, Grasp


def arm_in_use(ctx_robot, cfg, name: str) -> tuple[ArmInUse, Grasp]:
    """The arm ``name`` and its hand, with the configuration's grasp for that hand."""
    prof = ctx_robot.profile
    if name not in ctx_robot.arms:
        raise RomeoError(f"the door app's arm '{name}': robot '{prof.name}' has the arms "
                         f"{', '.join(ctx_robot.arms)}")
    arm = ctx_robot.arms[name]
    hand_name = cfg.hand or prof.hand_of(name)
    spec = prof.grippers[hand_name]
    sign = arm.spec.mirror_sign
    use = ArmInUse(name, arm, hand_name, ctx_robot.grippers[hand_name], spec, sign)
    g = cfg.grasp
    grasp = Grasp(g.grip_fraction, np.asarray(spec.grasp_region_center, float), g.palm_tilt, g.palm_yaw * sign)
    return use, grasp


def use_arm(ctx: DoorContext, name: str) -> None:
    """Use arm ``name`` and its hand from now on (before anything has moved it)."""
    ctx.arm, ctx.grasp = arm_in_use(ctx.robot, ctx.cfg, name)


def arms_to_try(ctx: DoorContext) -> list[str]:
    """The arm in use, then (when the configuration names none) the profile's other arms with a side."""
    if ctx.cfg.arm is not None:
        return [ctx.arm.name]
    return [ctx.arm.name] + [n for n, a in ctx.robot.profile.arms.items() if n != ctx.arm.name and a.side]


def arm_for_hinge(ctx: DoorContext) -> None:
    """With no arm configured, the arm on the perceived hinge's side.

    The handle's arc on a door opened toward the robot then runs away from
    the body, where the arm can follow it; where it crosses in front of the
    chest, the trunk turn that would help swings the body into the panel.
    """
    if ctx.cfg.arm is not None or ctx.door is None:
        return
    side = "left" if ctx.door.toward_hinge[1] > 0 else "right"  # base y is the robot's left
    match = [n for n, a in ctx.robot.profile.arms.items() if a.side == side]
    if match and match[0] != ctx.arm.name:
        use_arm(ctx, match[0])


def named_posture(ctx: DoorContext, role: str, arm: str | None = None) -> dict[str, float] | None:
    """The posture of ``role`` for ``arm`` (the one in use): the app's own (its configuration's
    ``postures``, such as ``look_door``), else the profile's (``rest``, ``ready``); ``None`` if neither has it."""
    arm = arm or ctx.arm.name
    own = ctx.cfg.postures.get(arm, {}).get(role)
    if own is not None:
        return own
    return ctx.robot.profile.postures.get(ctx.robot.profile.arms[arm].posture_name(role))


def posture(ctx: DoorContext, role: str) -> dict[str, float]:
    """The arm's joints in its posture of ``role`` (a joint the posture leaves out at 0)."""
    post = named_posture(ctx, role) or {}
    return {j: post.get(j, 0.0) for j in ctx.arm.chain.joint_names}


def seed_postures(ctx: DoorContext) -> list[dict[str, float]]:
    """The arm's joints in each of ``plan.seed_postures`` that there is for this arm."""
    found = (named_posture(ctx, n) for n in ctx.cfg.plan.seed_postures)
    return [{j: v for j, v in post.items() if j in ctx.arm.chain.joint_names} for post in found if post is not None]


def body_posture(ctx: DoorContext) -> dict[str, float]:
    """The joints the app never moves (the other arm), where the profile's rest posture holds them."""
    rest = ctx.robot.profile.postures.get("rest", {})
    return {j: v for j, v in rest.items() if j not in ctx.arm.chain.joint_names}
