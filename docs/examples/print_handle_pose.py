"""Find the door handle in simulation and print its pose in the robot's base frame.

Run from the repository root, after `source .venv/bin/activate`:

    python docs/examples/print_handle_pose.py
"""

import numpy as np

from romeo_sdk import open_robot
from romeo_sdk.perception import HandleLocalizer
from romeo_sdk.world import DoorSpec

with open_robot("pybullet", world=DoorSpec.random(3), seed=0) as robot:  # "pybullet?gui=1" for a window
    # a fixed look, forward-down to the right: the door app's right-arm look_door posture
    # (apps/door_opening/robots/romeo.toml); nothing here reads the simulator's ground truth
    robot.head.set_targets({"NeckYaw": -0.42, "NeckPitch": 0.5, "HeadPitch": 0.0}, speed=0.5)
    robot.clock.sleep(1.5)                       # simulated time, in lock-step: the head gets there

    loc = HandleLocalizer()                      # keep one per camera: it tracks across frames
    for _ in range(5):
        frame = robot.camera.read()              # rgb uint8 HxWx3, depth float32 metres (NaN = invalid)
        est = loc.localize(frame)                # status ok | no_door | no_handle | ambiguous
        robot.clock.sleep(0.05)

    if est.ok:
        T_base_handle = frame.T_base_camera @ est.T_camera_handle
        print(np.round(T_base_handle, 3))        # origin on the lever's axis, x along the lever, z out of the door
        print(est.summary())                     # axis point, lever length, stand-off, hinge side, confidence
    else:
        print("no handle pose:", est.summary())  # what was found instead, and why

    arm, hand = robot.right_arm, robot.right_hand
    arm.command_velocities({"RElbowYaw": 0.3})   # rad/s, held until the next command or the 100 ms watchdog
    robot.clock.sleep(0.05)
    hand.close()                                 # leaving the block stops the arms; hands keep their aperture
