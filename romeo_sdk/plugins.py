"""Plugins found through entry points: backends (``romeo_sdk.backends``) and apps (``romeo_sdk.apps``).

Both are loaded the same way and fail the same way: a name nobody installed,
or a plugin installed but broken (its own imports fail), each with what to do.
"""

from __future__ import annotations

from importlib import metadata
from typing import Any

from romeo_sdk.errors import RomeoError


def load_entry_point(group: str, name: str, what: str, error: type[RomeoError]) -> tuple[Any, str] | None:
    """The object that entry point ``name`` of ``group`` names, with its ``module:attr``; ``None`` where
    no such entry point is installed. One that fails to import raises ``error``, naming the ``what``."""
    for ep in metadata.entry_points(group=group):
        if ep.name == name:
            try:
                return ep.load(), ep.value
            except ImportError as e:
                raise error(f"{what} '{name}' is installed but cannot be imported ({e}); "
                            "reinstall its dependencies (scripts/bootstrap.sh)") from e
    return None
