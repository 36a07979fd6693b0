"""Pointing the camera: the head joints that put a point of the base frame on the optical axis.

For a tool that needs the camera on something it knows the place of (a
benchmark or evaluation looking at the door it set up), not an app's fixed
posture: it holds on any robot whose profile names its head's aim joints.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from romeo_sdk.control.ik import KinematicIK
from romeo_sdk.parts.camera import T_frame_optical

if TYPE_CHECKING:
    from romeo_sdk.robot import Robot


def head_toward(robot: Robot, target: np.ndarray) -> dict[str, float]:
    """Head targets (rad, the profile's aim joints) that point the first camera at ``target`` (base frame),
    with the arms and trunk where they are now."""
    cam = next(iter(robot.profile.cameras.values()))
    head = next(iter(robot.profile.heads.values()))
    ik = KinematicIK(robot.model)
    for part in (*robot.arms.values(), *robot.heads.values()):
        st = part.state()
        ik.set(dict(zip(st.names, st.position, strict=True)))
    ik.aim(cam.frame, T_frame_optical(cam), head.aim_joints, np.asarray(target, float))
    return ik.positions(head.aim_joints)
