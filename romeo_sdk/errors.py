"""Typed errors. Each message says what went wrong and what to do about it."""

from __future__ import annotations


class RomeoError(Exception):
    """Base class of every error romeo_sdk raises on purpose."""


class CommandError(RomeoError, ValueError):
    """A command was rejected (NaN/inf, wrong length, unknown joint). The part was stopped."""


class BackendNotFoundError(RomeoError, LookupError):
    """No installed backend plugin matches the URI's scheme."""


class BackendUnavailableError(RomeoError):
    """The backend is installed but cannot run here (not implemented yet, missing dependency)."""


class ModelNotFoundError(RomeoError, FileNotFoundError):
    """The robot description (URDF and meshes) could not be found."""


class ProfileError(RomeoError, ValueError):
    """A robot profile is malformed or inconsistent with its URDF."""


class DoorSpecError(RomeoError, ValueError):
    """A DoorSpec (or its JSON file) is malformed or out of range."""


class ConnectionLostError(RomeoError, ConnectionError):
    """The backend stopped answering; the robot was asked to hold still."""


class PerceptionInputError(RomeoError, ValueError):
    """A frame handed to perception is malformed (wrong size, intrinsics that do not match)."""


class ReplayEndedError(ConnectionLostError):
    """A replay was asked for data past the end of its recording (or before its start)."""


class AppNotFoundError(RomeoError, LookupError):
    """No installed app plugin has this name, or it cannot be loaded."""
