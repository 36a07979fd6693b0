"""Where the robot stands for a door: out of the way of the door it is to pull open.

``DoorSpec.random`` draws the robot's placement from ranges that let the arm
reach the handle and follow its arc; it knows nothing of the robot's body. A
pull door swings toward the robot, and in front of a wide door the panel
opened to the app's target passed through the robot's own arm at rest: on 44
of the 200 eval doors of ``romeo eval door --seed 0`` by more than 2 cm, and on
11 even at the 0.35 rad a success needs. Those doors could not be opened *and*
left with the arm at rest, whatever the app did. A person would stand back;
so does the robot here, asked of the simulator (the robot's own collision
shapes, so another profile gets its own answer).
"""

from __future__ import annotations

import copy
import math

from romeo_sdk.errors import DoorSpecError
from romeo_sdk.world.door_spec import DoorSpec

from ..config import DoorAppConfig

#: rad: the door app's opening target, which the robot must be clear of
SWING_ANGLE = DoorAppConfig().pull.open_angle
#: m: how near the panel swung to ``SWING_ANGLE`` may come to the robot at rest
SWING_MARGIN = 0.01
#: m: the farthest the robot steps back; a door needing more is refused, not silently made unreachable
MAX_STEP_BACK = 0.20


def stand_clear(spec: DoorSpec, profile: str = "romeo", angle: float = SWING_ANGLE,
                margin: float = SWING_MARGIN, backend: str = "pybullet") -> DoorSpec:
    """``spec`` with the robot stepped back along its heading until the door swung to ``angle`` misses it.

    Only ``robot.forward`` changes, and only where the panel would come
    nearer than ``margin`` to the robot at rest; any other door comes back
    equal. Each try asks the simulator once; a step back by ``d`` gains about
    ``d cos(angle)`` (the panel faces the robot at ``angle``), so two or three do.
    """
    from romeo_sdk.registry import open_robot

    out = copy.deepcopy(spec)
    start = spec.robot.forward
    for _ in range(8):
        with open_robot(backend, profile, world=out, seed=int(out.seed or 0)) as robot:
            gap = robot.ground_truth.swing_clearance(angle)
        if gap >= margin:
            return out.validate()
        forward = out.robot.forward + (margin - gap) / math.cos(angle) + 0.001
        if forward - start > MAX_STEP_BACK:
            break
        out.robot.forward = forward
    raise DoorSpecError(
        f"the door swung to {math.degrees(angle):.1f} deg comes {100 * gap:+.1f} cm from the robot at rest "
        f"(it must keep {100 * margin:.0f} cm), and stepping back (at most {100 * MAX_STEP_BACK:.0f} cm) did "
        f"not clear it: give the spec's robot.forward yourself, or pick a narrower door")
