"""romeo_sdk: a hardware-abstraction SDK for humanoid manipulation.

    from romeo_sdk import open_robot
    with open_robot("pybullet", seed=1) as robot:
        robot.right_arm.command_velocities([0.1, 0, 0, 0, 0, 0, 0, 0])
        robot.clock.sleep(0.5)
"""

from romeo_sdk.registry import installed_backends, open_robot, parse_uri

__version__ = "0.1.0"
__all__ = ["__version__", "installed_backends", "open_robot", "parse_uri"]
