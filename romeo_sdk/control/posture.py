"""Joint-space moves through the safe arm: a saturated P loop on the backend clock.

Until the whole-body controller lands this is how CLI tools bring an arm into
a named posture; it is also a handy test of the velocity interface.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from romeo_sdk.interfaces.arm import ArmChain
from romeo_sdk.interfaces.clock import Clock


def drive_to(
    arm: ArmChain,
    clock: Clock,
    targets: Mapping[str, float],
    timeout: float = 4.0,
    gain: float = 3.0,
    tolerance: float = 0.01,
    tick: float = 0.01,
    on_tick: Callable[[float], None] | None = None,
    straight: bool = False,
) -> bool:
    """Drive the named joints to ``targets`` (rad); True once all are within ``tolerance``.

    By default each joint closes its own error, saturated at its own speed
    limit, so the path bends where some joints saturate. ``straight=True``
    keeps the path on the straight line in joint space (where one joint would
    exceed its limit, all are slowed in proportion): for a caller that checked
    that line (against an open door, say) and must get the path it checked.
    """
    idx = [arm.joint_names.index(n) for n in targets]
    goal = np.array(list(targets.values()))
    goal = np.clip(goal, arm.limits.lower[idx], arm.limits.upper[idx])
    vmax = np.asarray(arm.limits.velocity, float)[idx]
    start = clock.now()
    reached = False
    while clock.now() - start < timeout:
        q = arm.positions()
        err = goal - q[idx]
        if np.all(np.abs(err) < tolerance):
            reached = True
            break
        v = np.zeros(len(arm.joint_names))
        v[idx] = gain * err
        if straight:
            v[idx] /= max(1.0, float(np.max(np.abs(v[idx]) / vmax)))
        if arm.limits.acceleration is not None:
            v = within_plan(v, arm.held_velocities(), arm.limits.acceleration * tick)
        arm.command_velocities(v)
        clock.sleep(tick)
        if on_tick is not None:
            on_tick(clock.now() - start)
    arm.stop()
    return reached


def within_plan(v: np.ndarray, held: np.ndarray, step: np.ndarray) -> np.ndarray:
    """``v``, or as far toward it from ``held`` as one tick of the braking plan allows (``step``, rad/s per
    joint; 0: no bound), every joint by the same share of its change.

    The safety layer would bound each joint's change on its own, and a joint-space line (a path checked
    against an open door) would bend wherever one joint ramps longer than another; scaling the whole
    change keeps the velocity on the line.
    """
    d = np.asarray(v, float) - held
    share = np.max(np.abs(d) / np.where(step > 0.0, step, np.inf), initial=0.0)
    return held + d / max(1.0, float(share))

