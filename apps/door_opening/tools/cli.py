"""``romeo door``: one door-opening episode from the command line; ``episode_runner`` for ``romeo replay``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import Any

from romeo_sdk.cli.arguments import seed as seed_arg
from romeo_sdk.errors import RomeoError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", default="pybullet", help="backend URI: pybullet, replay:FILE.mcap, naoqi://HOST:PORT")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--door-seed", type=seed_arg, default=0, help="random door from this seed (simulation)")
    g.add_argument("--door", help="a DoorSpec JSON file (e.g. a failing door from romeo eval door)")
    p.add_argument("--handles", help="folder of mesh-handle folders to mix into random doors")
    p.add_argument("--seed", type=seed_arg, default=None, help="backend seed (default: the door seed)")
    p.add_argument("--close", action="store_true", help="close the door again after opening it")
    p.add_argument("--arm", help="the profile's arm to use, e.g. right_arm (default: the arm on the side of the "
                                 "hinge the robot perceives)")
    p.add_argument("--record", help="record the run to this MCAP file (opens in Foxglove)")
    p.add_argument("--gui", action="store_true", help="show the PyBullet window")
    p.add_argument("--step", action="store_true", help="wait for Enter before each phase (as the 2017 demo's clicks)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change a parameter of the app, e.g. pull.speed=0.3 (see apps/door_opening/config.py); "
                        "perception.NAME for the localizer's")
    p.add_argument("--json", help="write the episode report here")
    p.add_argument("--write-door", metavar="FILE",
                   help="write the door this command would run on (DoorSpec JSON) and exit: e.g. for "
                        "romeo naoqi-stub --door FILE, then romeo door --backend naoqi://...")
    p.add_argument("--overview", help="write a third-person PNG of the end state here (simulation)")


def progress(robot, phases: list[str]):
    """A phase progress bar and the hook that drives it (phase outcomes printed above the bar)."""
    from tqdm import tqdm

    bar = tqdm(total=len(phases), desc="door", unit="phase", file=sys.stderr,
               bar_format="{desc} |{bar}| {n}/{total} phases [{elapsed}]")

    def on_phase(name: str, event: str, detail: str) -> None:
        t = robot.clock.now()
        if event == "start":
            bar.set_description_str(f"{name:>14s}")
        elif event in ("ok", "failed", "retry"):
            tqdm.write(f"[{t:6.2f} s] {name:14s} {event:6s} {detail}", file=sys.stderr)
            if event == "ok" and name in phases:
                bar.update(1)
        elif name == "abort" or event == "note":
            tqdm.write(f"[{t:6.2f} s] {name:14s} {event:6s} {detail}", file=sys.stderr)

    return bar, on_phase


def episode_runner(meta: Mapping[str, str], overrides: Mapping[str, Any], show_progress: bool = False):
    """The app as a recording says it ran (its configuration, ``close``), with ``overrides``.

    The configuration is checked here, before any robot is opened; the returned
    function runs the episode on a robot.
    """
    from apps.door_opening import CLOSE_PHASES, OPEN_PHASES, DoorAppConfig, DoorOpeningApp

    config = DoorAppConfig.from_json(meta.get("config", "{}")).with_overrides(dict(overrides))
    close = meta.get("close") == "true"
    phases = list(OPEN_PHASES) + (list(CLOSE_PHASES) if close else [])

    def run_on(robot):
        if not show_progress:
            return DoorOpeningApp(robot, config).run(close=close)
        bar, on_phase = progress(robot, phases)
        try:
            return DoorOpeningApp(robot, config, on_phase=on_phase).run(close=close)
        finally:
            bar.close()

    return run_on


def run(args: argparse.Namespace) -> int:
    from apps.door_opening import CLOSE_PHASES, OPEN_PHASES, DoorAppConfig, DoorOpeningApp
    from romeo_sdk.cli.replay import parse_overrides
    from romeo_sdk.registry import open_robot

    from .scene import door_from_args

    # the configuration first: a typo in --set is refused before anything opens or moves
    overrides = parse_overrides(args.set)
    if args.arm is not None:
        overrides["arm"] = args.arm
    config = DoorAppConfig.for_robot("romeo").with_overrides(overrides, where="--set")
    uri, sim = _backend_uri(args)
    if args.door and not sim and not args.write_door:
        raise RomeoError(f"--door {args.door}: a DoorSpec builds a simulated door, and {args.backend} brings its own "
                         f"(a NAOqi stub serves one: romeo naoqi-stub --door {args.door}); drop --door, or use "
                         "--backend pybullet")
    if args.write_door:
        door_from_args(args).save(args.write_door)
        print(f"wrote {args.write_door} (romeo naoqi-stub --door {args.write_door} serves it)")
        return 0
    spec = door_from_args(args) if sim else None
    seed = args.seed if args.seed is not None else (spec.seed or 0 if spec is not None else 0)
    if spec is not None:
        print(f"door: {spec.to_json(indent=None)}", file=sys.stderr)
    phases = list(OPEN_PHASES) + (list(CLOSE_PHASES) if args.close else [])
    with open_robot(uri, world=spec, seed=seed, record=args.record) as robot:
        bar, on_phase = progress(robot, phases)

        def before(name: str) -> None:
            bar.clear()
            input(f"next phase: {name} - press Enter ")

        if args.arm is not None and args.arm not in robot.arms:
            raise RomeoError(f"--arm {args.arm}: robot '{robot.profile.name}' has the arms {', '.join(robot.arms)}")
        if robot.profile.name != config.robot:
            config = DoorAppConfig.for_robot(robot.profile.name).with_overrides(overrides, where="--set")
        app = DoorOpeningApp(robot, config, on_phase=on_phase, before_phase=before if args.step else None)
        result = app.run(close=args.close)
        bar.close()
        report = robot.hardware.replay_report()
        truth = _truth(robot, args.overview)
    _report(args, result, report, spec, truth)
    return 0 if result.ok else 1


def _backend_uri(args: argparse.Namespace) -> tuple[str, bool]:
    """The backend URI (with the window asked for, on PyBullet) and whether it is the simulator."""
    sim = args.backend.split("?")[0].split(":")[0] == "pybullet"
    uri = args.backend
    if args.gui:
        if not sim:
            raise RomeoError("--gui needs the pybullet backend")
        uri += ("&" if "?" in uri else "?") + "gui=1"
    return uri, sim


def _truth(robot, overview: str | None) -> dict | None:
    """The simulator's word on how the episode ended, for the report only (the app never saw it)."""
    gt = robot.ground_truth
    if gt is None:
        return None
    if overview:
        from romeo_sdk.imaging import write_png

        print(f"wrote {write_png(overview, gt.overview_image(960, 720))}")
    return {"hinge_rad": gt.hinge_angle(), "latched": gt.latched(), "handle_rad": gt.handle_angle(),
            "grasped": gt.grasped()}


def _report(args: argparse.Namespace, result, report, spec, truth: dict | None) -> None:
    from romeo_sdk.figures import write_figures

    print(result.one_line())
    if report is not None:
        print(report.render())
    if args.json:
        data = result.to_dict()
        if spec is not None:
            data["door"] = spec.to_dict()
        if truth is not None:
            data["ground_truth"] = truth
        write_figures(args.json, data)
    if args.record:
        print(f"wrote {args.record} (romeo inspect {args.record})")
