"""The door app as an ``romeo_sdk.apps`` plugin: how the SDK's commands find it without importing it.

``romeo replay`` re-runs a recorded door episode through ``episode``; the
commands the app adds (``romeo door``, ``romeo snapshot``, ``romeo eval
door``) are declared here and import their code only when run.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import Any

from romeo_sdk.app_plugins import AppPlugin, CommandGroups, EpisodeRunner
from romeo_sdk.cli.arguments import seed as seed_arg
from romeo_sdk.evaluation.executor import add_executor_arguments


class DoorOpeningPlugin(AppPlugin):
    name = "door_opening"
    description = "find a door handle with the RGB-D camera, open the door (and close it again)"

    def episode(self, meta: Mapping[str, str], overrides: Mapping[str, Any], progress: bool = False
                ) -> EpisodeRunner:
        from .tools.cli import episode_runner

        return episode_runner(meta, overrides, progress)

    def add_commands(self, groups: CommandGroups) -> None:
        from .tools import cli, snapshot

        dp = groups.root.add_parser("door", help="open (and --close) a door: the door app, live phase "
                                                 "progress, JSON report")
        cli.add_arguments(dp)
        dp.set_defaults(fn=_run("cli"))
        sp = groups.root.add_parser("snapshot", help="write camera RGB, depth and an overview PNG of a door scene")
        snapshot.add_arguments(sp)
        sp.set_defaults(fn=_run("snapshot"))
        de = groups.eval.add_parser("door", help="the door app on N random doors, judged from ground truth "
                                                 "(JSON + PNG)")
        de.add_argument("--doors", type=int, default=20)
        de.add_argument("--seed", type=seed_arg, default=0)
        de.add_argument("--workers", type=int, default=2,
                        help="parallel processes (with --executor ray and no --address: the local cluster's CPUs)")
        add_executor_arguments(de)
        de.add_argument("--mode", choices=["ours", "seed", "both"], default="ours",
                        help="the app, the 2017 recipe, or both on the same doors")
        de.add_argument("--close", action="store_true", help="also close each door and judge that")
        de.add_argument("--handles", help="folder of mesh-handle folders (default: ../shared/handles or "
                                          "$ROMEO_HANDLES)")
        de.add_argument("--backend", default="pybullet",
                        help="the simulator URI every episode runs on (e.g. pybullet?renderer=egl)")
        de.add_argument("--json", default="out/eval_door.json")
        de.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a door-app setting for every episode, as for romeo door (repeatable; "
                             "e.g. pull.speed=0.2); unknown names are refused")
        de.add_argument("--resume", action="store_true",
                        help="run only the doors a killed run of this evaluation left undone (its journal, "
                             "NAME.episodes.jsonl beside --json)")
        de.set_defaults(fn=_run("eval_door"))


def _run(module: str):
    """The ``run(args)`` of ``tools.<module>``, imported when the command runs."""

    def run(args: argparse.Namespace) -> int:
        from importlib import import_module

        return import_module(f"{__package__}.tools.{module}").run(args)

    return run


plugin = DoorOpeningPlugin()
