"""Short recorded PyBullet runs that tests cut, corrupt and replay: the arm, a hand and the camera."""

from __future__ import annotations

from pathlib import Path

from romeo_sdk import open_robot


def record_arm_run(path: Path, ticks: int, camera_every: int, app: str | None = None) -> Path:
    """``ticks`` control ticks of RElbowYaw at 0.3 rad/s for the first 100, then held; a QVGA frame every
    ``camera_every`` ticks; ``app`` named in the metadata as a recorded app run would be."""
    with open_robot("pybullet", seed=3, record=path) as r:
        r.camera.set_resolution("qvga")
        if app is not None:
            r.events.add_metadata("romeo.app", {"app": app})
        for i in range(ticks):
            r.right_arm.command_velocities({"RElbowYaw": 0.3 if i < 100 else 0.0})
            r.right_hand.aperture()
            r.clock.sleep(0.01)
            if i % camera_every == 0:
                r.camera.read()
    return path
