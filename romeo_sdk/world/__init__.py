"""Sim-agnostic descriptions of the worlds the apps act in."""

from romeo_sdk.world.door_spec import DoorSpec, HandleSpec, LatchSpec, RobotPlacement

__all__ = ["DoorSpec", "HandleSpec", "LatchSpec", "RobotPlacement"]
