"""Robot profiles as data."""

from romeo_sdk.profiles.profile import RobotProfile, available_profiles, load_profile

__all__ = ["RobotProfile", "available_profiles", "load_profile"]
