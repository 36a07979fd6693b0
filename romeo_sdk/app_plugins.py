"""Application plugins: found through the ``romeo_sdk.apps`` entry-point group, as backends are.

The SDK never imports an app. What it needs of one (to re-run it on a
recording for ``romeo replay``, to run an episode in a benchmark, the commands
it adds to ``romeo``) it asks of the app's plugin object, which is loaded only
when asked for, so a broken or heavy app costs nothing to the users of another.
"""

from __future__ import annotations

import argparse
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import TYPE_CHECKING, Any, Protocol

from romeo_sdk.errors import AppNotFoundError
from romeo_sdk.plugins import load_entry_point

if TYPE_CHECKING:
    from romeo_sdk.robot import Robot

ENTRY_POINT_GROUP = "romeo_sdk.apps"
#: functions ``add(groups: CommandGroups)`` that add a plugin's own commands (a backend's, e.g. a stub server)
COMMANDS_GROUP = "romeo_sdk.commands"


class AppResult(Protocol):
    """What an episode of any app reports."""

    success: bool

    @property
    def ok(self) -> bool:
        """Whether the episode did all it was asked to (an app's ``success`` may cover only part of it)."""

    def one_line(self) -> str: ...

    def to_dict(self) -> dict[str, Any]: ...


EpisodeRunner = Callable[["Robot"], AppResult]


@dataclass(frozen=True)
class CommandGroups:
    """Where a plugin adds its commands: ``romeo NAME``, ``romeo eval NAME`` and ``romeo bench NAME``.

    Each command sets ``fn`` (``parser.set_defaults(fn=...)``): a function of the
    parsed arguments returning the exit status.
    """

    root: argparse._SubParsersAction
    eval: argparse._SubParsersAction
    bench: argparse._SubParsersAction


class AppPlugin(ABC):
    """The object an entry point of the ``romeo_sdk.apps`` group names."""

    name: str = ""
    description: str = ""

    @abstractmethod
    def episode(self, meta: Mapping[str, str], overrides: Mapping[str, Any], progress: bool = False
                ) -> EpisodeRunner:
        """The episode that ``meta`` (a recording's ``romeo.app`` metadata) describes, with ``overrides``.

        The configuration is checked here, before any robot is opened, so a
        typo in an override is refused before anything moves. ``progress``
        shows the episode's progress on stderr.
        """

    def add_commands(self, groups: CommandGroups) -> None:  # noqa: B027 (optional: an app may add none)
        """Add this app's commands to the ``romeo`` command line (none by default)."""


def installed_apps() -> dict[str, str]:
    """Entry-point name -> ``module:attr``, for every installed app plugin."""
    return dict(sorted((ep.name, ep.value) for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)))


def load_app(name: str) -> AppPlugin:
    found = load_entry_point(ENTRY_POINT_GROUP, name, "app", AppNotFoundError)
    if found is not None:
        obj, value = found
        plugin = obj() if isinstance(obj, type) else obj
        if not isinstance(plugin, AppPlugin):
            raise AppNotFoundError(f"entry point '{name}' ({value}) is not an AppPlugin")
        return plugin
    names = ", ".join(installed_apps()) or "none"
    raise AppNotFoundError(f"no app '{name}' is installed (installed apps: {names}); "
                           "install it, e.g. pip install -e . for the door app")


def load_apps() -> list[AppPlugin]:
    """Every installed app that loads (one that does not is left out, not fatal to the others)."""
    out = []
    for name in installed_apps():
        try:
            out.append(load_app(name))
        except AppNotFoundError:
            continue
    return out


def load_command_plugins() -> list[Callable[[CommandGroups], None]]:
    """Every installed ``romeo_sdk.commands`` function that imports (a broken one is left out)."""
    out = []
    for ep in sorted(metadata.entry_points(group=COMMANDS_GROUP), key=lambda e: e.name):
        try:
            out.append(ep.load())
        except ImportError:
            continue
    return out
