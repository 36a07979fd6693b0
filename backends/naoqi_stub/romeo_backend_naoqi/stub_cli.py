"""``romeo naoqi-stub``: serve a simulated robot over the NAOqi protocol until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from functools import partial

from romeo_sdk.cli.arguments import seed as seed_arg
from romeo_sdk.errors import CommandError, RomeoError
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import load_profile
from romeo_sdk.world.door_spec import DoorSpec

from .world import World

SWITCH_INTERVAL = 0.0002  # s


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", default="tcp://127.0.0.1:9559",
                   help="where clients connect (default loopback; another address is announced on stderr)")
    p.add_argument("--world", default="pybullet",
                   help="pybullet (the door scene; any pybullet URI, e.g. pybullet?renderer=egl) or kinematic "
                        "(no physics, a flat wall for a camera: the fast world for tests)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--door-seed", type=seed_arg, default=0, help="the door DoorSpec.random draws from this seed")
    g.add_argument("--door", help="a DoorSpec JSON file (romeo door --write-door FILE writes the door "
                                  "romeo door runs on)")
    p.add_argument("--seed", type=seed_arg, default=None, help="simulator seed (default: the door's)")
    p.add_argument("--profile", default="romeo", help="the robot profile to serve")


def build_world(world: str, profile: str, door_seed: int = 0, door: str | None = None,
                seed: int | None = None, in_process: bool = False) -> World:
    """The world ``--world`` names, with its door; a simulator runs in a process of its own
    (``WorldProcess``) unless ``in_process``."""
    from .world import KinematicWorld

    if world == "kinematic":
        prof = load_profile(profile)
        return KinematicWorld(prof, KinematicModel(prof))
    if world.split("?")[0] != "pybullet":
        raise CommandError(f"--world is pybullet[?OPTIONS] or kinematic, got {world!r}")
    spec = DoorSpec.load(door) if door else DoorSpec.random(door_seed)
    sim_seed = (spec.seed or 0) if seed is None else seed
    factory = partial(_door_world, world, profile, spec.to_json(indent=None), sim_seed)
    if in_process:
        return factory()
    from .world_process import WorldProcess

    return WorldProcess(factory)


def _door_world(uri: str, profile: str, spec_json: str, seed: int) -> World:
    """The PyBullet door world (module level, so a spawned process can build it from its arguments)."""
    from .hardware_world import HardwareWorld

    prof = load_profile(profile)
    return HardwareWorld(uri, prof, KinematicModel(prof), world=DoorSpec.from_json(spec_json), seed=seed)


def run(args: argparse.Namespace) -> int:
    from . import quiet_qi
    from .server import StubServer

    quiet_qi()
    # the motion cycle and a world's physics are Python holding the GIL: a client's call waiting for it
    # would wait out the interpreter's 5 ms switch interval, twice per call
    sys.setswitchinterval(SWITCH_INTERVAL)
    profile = load_profile(args.profile)
    model = KinematicModel(profile)
    world = build_world(args.world, args.profile, args.door_seed, args.door, args.seed)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    server = StubServer(world, profile, model, args.listen)
    try:
        server.start()
    except RomeoError:
        world.close()
        raise
    what = "a door world" if args.world != "kinematic" else "the kinematic world"
    print(f"naoqi-stub: {profile.name} in {what}, listening on {server.url} (Ctrl-C stops)", flush=True)
    try:
        while not done.wait(0.2):
            pass
    finally:
        server.stop()
        print(f"naoqi-stub: stopped ({server.disconnects} client disconnects, "
              f"{server.late_cycles} motion cycles late)", file=sys.stderr, flush=True)
    # everything is closed; libqi's own threads abort the interpreter's exit ("terminate called
    # without an active exception"), so leave without it
    sys.stdout.flush()
    os._exit(0)
