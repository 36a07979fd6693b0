"""The commands this package adds to ``romeo`` (the ``romeo_sdk.commands`` entry point): light to import,
each importing its code only when run."""

from __future__ import annotations

import argparse

from romeo_sdk.app_plugins import CommandGroups


def add_commands(groups: CommandGroups) -> None:
    from . import stub_cli

    sp = groups.root.add_parser("naoqi-stub", help="serve a simulated robot over the NAOqi protocol "
                                                   "(ALMotion, ALVideoDevice, ALMemory, ALRobotPosture)")
    stub_cli.add_arguments(sp)
    sp.set_defaults(fn=stub_cli.run)
    bp = groups.bench.add_parser("naoqi", help="the NAOqi protocol on loopback: call latency, image rates, "
                                               "velocity emulation, stop after a client is killed")
    bp.add_argument("--json", default="out/bench_naoqi.json")
    bp.add_argument("--seconds", type=float, default=3.0, help="how long each rate is measured")
    bp.set_defaults(fn=_bench)


def _bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    return run_bench(args)
