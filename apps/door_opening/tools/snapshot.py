"""``romeo snapshot``: camera RGB, depth and an overview PNG of a door scene, with the handle estimate drawn."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from romeo_sdk.cli.arguments import seed as seed_arg


def add_arguments(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--backend", default="pybullet", help="backend URI (default: pybullet)")
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--door-seed", type=seed_arg, default=0, help="random door from this seed")
    g.add_argument("--door", help="a DoorSpec JSON file")
    sp.add_argument("--handles", help="folder of mesh-handle folders to mix into random doors")
    sp.add_argument("--seed", type=seed_arg, default=0, help="backend seed (sensor noise)")
    sp.add_argument("--resolution", default="vga", help="camera resolution (vga, qvga)")
    sp.add_argument("--arm-rest", action="store_true", help="leave the arm at rest")
    sp.add_argument("--out", default="out/snapshot", help="output folder")
    sp.add_argument("--no-localize", action="store_true", help="skip the handle localizer (handle.png)")
    sp.add_argument("--record", help="record the run to this MCAP file (opens in Foxglove)")


SETTLE_S = 4.0  # simulated seconds the scene is given before the snapshot
HEAD_UP_S = 1.5  # the head comes up (and the localizer starts) this soon
LOOK_EVERY_S = 0.25  # the localizer looks this often, as an app would


def run(args: argparse.Namespace) -> int:
    from romeo_sdk.imaging import depth_to_colour, write_png
    from romeo_sdk.registry import open_robot

    from .scene import door_from_args

    spec = door_from_args(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    spec.save(out / "door.json")
    print(f"door: {spec.to_json(indent=None)}")
    loc = None
    if not args.no_localize:
        from romeo_sdk.perception import HandleLocalizer

        loc = HandleLocalizer()
    with open_robot(args.backend, world=spec, seed=args.seed, record=args.record) as robot:
        _settle(robot, spec, args, loc)
        frame = robot.camera.read()
        k = frame.intrinsics
        paths = [
            write_png(out / "rgb.png", frame.rgb),
            write_png(out / "depth.png", depth_to_colour(frame.depth, k.min_range, k.max_range)),
        ]
        gt = robot.ground_truth
        if gt is not None:
            paths.append(write_png(out / "overview.png", gt.overview_image(960, 720)))
        if loc is not None:
            paths.append(_handle_png(loc, frame, gt, out / "handle.png"))
    valid = float((frame.depth == frame.depth).mean())
    print(f"camera {k.width}x{k.height}, fov {k.fov_deg[0]:.1f}x{k.fov_deg[1]:.1f} deg, "
          f"{100 * valid:.0f}% valid depth, t={frame.stamp:.2f} s")
    for p in paths:
        print(f"wrote {p}")
    print(f"wrote {out / 'door.json'} (reproduce with --door {out / 'door.json'})")
    return 0


def _settle(robot, spec, args: argparse.Namespace, loc) -> None:
    """The head to the door app's look posture, the arm to ready (unless ``--arm-rest``), the localizer
    tracking meanwhile: the head comes up with the arm at rest, so the first look sees the handle alone,
    then the arm rises into view."""
    from tqdm import tqdm

    from romeo_sdk.control.posture import drive_to

    from ..config import DoorAppConfig

    prof, clock = robot.profile, robot.clock
    spec_arm = prof.arm_on(spec.robot.shoulder)  # the arm the door's placement is for
    head, arm, cam = robot.head, robot.arms[spec_arm.name], robot.camera
    look = DoorAppConfig.for_robot(prof.name).postures[spec_arm.name]["look_door"]
    head.set_targets({j: look[j] for j in head.joint_names if j in look}, speed=0.5)
    ready = prof.posture(spec_arm.posture_name("ready"), arm.joint_names)
    cam.set_resolution(args.resolution)
    with tqdm(total=SETTLE_S, desc="settling the scene", unit="sim s", file=sys.stderr,
              bar_format="{desc}: {n:.1f}/{total:.1f} {unit} |{bar}|", mininterval=0.5) as bar:
        last_look = [-1.0]

        def tick(_: float = 0.0) -> None:
            t = clock.now()
            bar.update(max(0.0, min(t, SETTLE_S) - bar.n))
            if loc is not None and t >= HEAD_UP_S and t - last_look[0] >= LOOK_EVERY_S:
                loc.localize(cam.read())
                last_look[0] = t

        while clock.now() < HEAD_UP_S:
            clock.sleep(0.05)
            tick()
        if not args.arm_rest:
            drive_to(arm, clock, ready, timeout=2.5, on_tick=tick)
        while clock.now() < SETTLE_S:
            clock.sleep(0.05)
            tick()


def _handle_png(loc, frame, gt, path: Path) -> Path:
    """The handle estimate drawn over the camera image (the truth beside it, in a simulator)."""
    from romeo_sdk.imaging import write_png
    from romeo_sdk.perception.overlay import draw_estimate

    est = loc.localize(frame)
    print(f"handle: {est.summary()}")
    T_true = None
    if gt is not None:
        from romeo_sdk.evaluation.handle_error import ground_truth_error
        from romeo_sdk.geometry import inv_T

        T_true = inv_T(frame.T_base_camera) @ gt.T_base_handle()
        if est.ok:
            err = ground_truth_error(est, T_true)
            print(f"  vs ground truth: axis point {err['position_mm']:.1f} mm, "
                  f"lever {err['axis_deg']:.1f} deg, door normal {err['normal_deg']:.2f} deg")
    overlay = draw_estimate(frame.rgb, frame.intrinsics, est.T_camera_handle, T_true, length=est.length or 0.1)
    return write_png(path, overlay)
