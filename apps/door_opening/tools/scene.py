"""The door a command runs on: a spec file as given, or a drawn door with the robot out of its swing."""

from __future__ import annotations

import argparse

from romeo_sdk.world.door_spec import DoorSpec
from romeo_sdk.world.handles import handle_dirs


def door_from_args(args: argparse.Namespace) -> DoorSpec:
    """``--door FILE`` as it is, else ``DoorSpec.random(--door-seed)`` stepped clear of the door's swing."""
    if getattr(args, "door", None):
        return DoorSpec.load(args.door)
    from .stance import stand_clear

    return stand_clear(DoorSpec.random(args.door_seed, mesh_handle_dirs=handle_dirs(getattr(args, "handles", None))))
