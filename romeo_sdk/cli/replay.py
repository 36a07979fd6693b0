"""``romeo replay FILE.mcap [--check]``: re-run the recorded app on its recording and say where it departs.

The recording names the app and its configuration (metadata ``romeo.app``);
the app runs unchanged on the ``replay`` backend, which feeds it the recorded
sensors and holds its commands, phase events and estimates to the recorded
ones. ``--set NAME=VALUE`` changes a parameter of the re-run (e.g.
``perception.plane_threshold=0.02``) to see what that parameter does to it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from importlib import import_module

from romeo_sdk.errors import RomeoError

# app name in a recording -> "module:function(app_meta, overrides)", which checks the configuration
# and returns the function that runs the episode on a robot
APPS = {"door_opening": "apps.door_opening.cli:replayer"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="an MCAP recording of an app run (romeo door --record FILE.mcap)")
    p.add_argument("--check", action="store_true",
                   help="exit 1 when the re-run departs from the recording (the regression test of a bug)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change an app parameter for the re-run; perception.NAME for the localizer's")
    p.add_argument("--tolerance", type=float, default=0.0,
                   help="value tolerance (default: bit-exact for simulator recordings, 1e-3 otherwise)")
    p.add_argument("--speed", type=float, default=0.0, help="pace at this many times real time (default: flat out)")
    p.add_argument("--json", help="write the re-run's result and the comparison here")


def parse_overrides(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, sep, raw = item.partition("=")
        if not sep or not name.strip():
            raise RomeoError(f"--set needs NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = json.loads(raw)
        except ValueError:
            out[name.strip()] = raw  # a bare word is a string
    return out


def run(args: argparse.Namespace) -> int:
    from romeo_sdk.figures import write_figures
    from romeo_sdk.recording.inspect import summarize
    from romeo_sdk.registry import open_robot

    overrides = parse_overrides(args.set)
    summary = summarize(args.file)
    app_meta = summary.metadata.get("romeo.app")
    if not app_meta or app_meta.get("app") not in APPS:
        raise RomeoError(f"{args.file} holds no app run to replay (no romeo.app metadata naming one of "
                         f"{', '.join(APPS)}); record one with `romeo door --record FILE.mcap`")
    if summary.recovered_note:
        print(f"recording: {summary.recovered_note}", file=sys.stderr)
    module, func = APPS[app_meta["app"]].split(":")
    rerun = getattr(import_module(module), func)(app_meta, overrides)
    robot_name = summary.metadata.get("romeo", {}).get("robot", "romeo")
    query = "&".join(f"{k}={v}" for k, v in (("speed", args.speed), ("tolerance", args.tolerance)) if v)
    uri = f"replay:{args.file}" + (f"?{query}" if query else "")
    w0 = time.perf_counter()
    with open_robot(uri, profile=robot_name) as robot:
        try:
            result = rerun(robot)
        except RomeoError as e:  # the re-run may outrun the recording; the comparison says where
            print(f"the re-run stopped: {e}", file=sys.stderr)
            result = None
        report = robot.hardware.replay_report()
        replayed_s = robot.clock.now() - (summary.start_s or 0.0)
    wall = time.perf_counter() - w0
    if result is not None:
        print(result.one_line())
    print(report.render())
    speed = replayed_s / wall if wall > 0 else float("inf")
    print(f"replayed {replayed_s:.1f} s of recording in {wall:.1f} s wall: {speed:.1f}x real time")
    if args.json:
        write_figures(args.json, {"file": args.file, "overrides": overrides,
                                  "result": result.to_dict() if result is not None else None,
                                  "check": report.to_dict(), "wall_s": wall, "replayed_s": replayed_s,
                                  "replay_speed_x": speed})
    if args.check:
        return 0 if report.ok else 1
    return 0 if result is not None and result.success else 1
