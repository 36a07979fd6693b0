"""The ``romeo`` command line."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from romeo_sdk.errors import RomeoError


def _handle_dirs(arg: str | None) -> list[Path]:
    """Folders of mesh handles to mix into random doors (``--handles DIR`` or $ROMEO_HANDLES)."""
    root = arg or os.environ.get("ROMEO_HANDLES")
    if not root:
        return []
    base = Path(root)
    if not base.is_dir():
        raise RomeoError(f"handle mesh folder not found: {base}")
    return sorted(d for d in base.iterdir() if d.is_dir() and any(d.glob("*.stl")))


def door_from_args(args: argparse.Namespace):
    from romeo_sdk.world.door_spec import DoorSpec

    if getattr(args, "door", None):
        return DoorSpec.load(args.door)
    from romeo_sdk.world.stance import stand_clear

    # a drawn door, with the robot out of its swing; a spec file is taken as given
    return stand_clear(DoorSpec.random(args.door_seed, mesh_handle_dirs=_handle_dirs(getattr(args, "handles", None))))


def cmd_backends(args: argparse.Namespace) -> int:
    from romeo_sdk.registry import installed_backends, load_backend

    infos = installed_backends()
    if not infos:
        print("no backends installed (pip install ./backends/pybullet)")
        return 1
    for name, info in infos.items():
        try:
            b = load_backend(name)
            status = "ready" if b.available else "not implemented yet"
            desc = b.description
        except RomeoError as e:
            status, desc = "broken", str(e)
        print(f"{name:10s} {status:20s} {desc}  [{info.distribution}]")
    return 0


def cmd_snapshot(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from romeo_sdk.control.posture import drive_to
    from romeo_sdk.imaging import depth_to_colour, write_png
    from romeo_sdk.registry import open_robot

    spec = door_from_args(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    spec.save(out / "door.json")
    print(f"door: {spec.to_json(indent=None)}")
    loc = None
    if not args.no_localize:
        from romeo_sdk.perception import HandleLocalizer

        loc = HandleLocalizer()
    est = None
    with open_robot(args.backend, world=spec, seed=args.seed, record=args.record) as robot:
        prof, clock = robot.profile, robot.clock
        spec_arm = prof.arm_on(spec.robot.shoulder)  # the arm the door's placement is for
        head, arm, cam = robot.head, robot.arms[spec_arm.name], robot.camera
        head.set_targets(prof.posture(spec_arm.posture_name("look_door"), head.joint_names), speed=0.5)
        ready = prof.posture(spec_arm.posture_name("ready"), arm.joint_names)
        cam.set_resolution(args.resolution)
        total = 4.0
        with tqdm(total=total, desc="settling the scene", unit="sim s", file=sys.stderr,
                  bar_format="{desc}: {n:.1f}/{total:.1f} {unit} |{bar}|", mininterval=0.5) as bar:
            last_look = [-1.0]

            def tick(_: float = 0.0) -> None:
                nonlocal est
                t = clock.now()
                bar.update(max(0.0, min(t, total) - bar.n))
                # the localizer looks every 0.25 s once the head is up, as an app would
                if loc is not None and t >= 1.5 and t - last_look[0] >= 0.25:
                    est = loc.localize(cam.read())
                    last_look[0] = t

            # the head comes up with the arm at rest, so the first look sees the handle alone;
            # then the arm rises into view and the localizer keeps tracking
            while clock.now() < 1.5:
                clock.sleep(0.05)
                tick()
            if not args.arm_rest:
                drive_to(arm, clock, ready, timeout=2.5, on_tick=tick)
            while clock.now() < total:
                clock.sleep(0.05)
                tick()
        frame = cam.read()
        k = frame.intrinsics
        paths = [
            write_png(out / "rgb.png", frame.rgb),
            write_png(out / "depth.png", depth_to_colour(frame.depth, k.min_range, k.max_range)),
        ]
        gt = robot.ground_truth
        if gt is not None:
            paths.append(write_png(out / "overview.png", gt.overview_image(960, 720)))
        if loc is not None:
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
            overlay = draw_estimate(frame.rgb, k, est.T_camera_handle, T_true, length=est.length or 0.1)
            paths.append(write_png(out / "handle.png", overlay))
    valid = float((frame.depth == frame.depth).mean())
    print(f"camera {k.width}x{k.height}, fov {k.fov_deg[0]:.1f}x{k.fov_deg[1]:.1f} deg, "
          f"{100 * valid:.0f}% valid depth, t={frame.stamp:.2f} s")
    for p in paths:
        print(f"wrote {p}")
    print(f"wrote {out / 'door.json'} (reproduce with --door {out / 'door.json'})")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from romeo_sdk.bench import run_bench

    return run_bench(args)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="romeo", description="romeo_sdk command line")
    sub = ap.add_subparsers(dest="cmd", required=True)

    sub.add_parser("backends", help="list the installed backends").set_defaults(fn=cmd_backends)

    dp = sub.add_parser("door", help="open (and --close) a door: the door app, live phase progress, JSON report")
    from apps.door_opening.cli import add_arguments as door_arguments

    door_arguments(dp)
    dp.set_defaults(fn=cmd_door)

    sp = sub.add_parser("snapshot", help="write camera RGB, depth and an overview PNG of a door scene")
    sp.add_argument("--backend", default="pybullet", help="backend URI (default: pybullet)")
    g = sp.add_mutually_exclusive_group()
    g.add_argument("--door-seed", type=int, default=0, help="random door from this seed")
    g.add_argument("--door", help="a DoorSpec JSON file")
    sp.add_argument("--handles", help="folder of mesh-handle folders to mix into random doors")
    sp.add_argument("--seed", type=int, default=0, help="backend seed (sensor noise)")
    sp.add_argument("--resolution", default="vga", help="camera resolution (vga, qvga)")
    sp.add_argument("--arm-rest", action="store_true", help="leave the arm at rest")
    sp.add_argument("--out", default="out/snapshot", help="output folder")
    sp.add_argument("--no-localize", action="store_true", help="skip the handle localizer (handle.png)")
    sp.add_argument("--record", help="record the run to this MCAP file (opens in Foxglove)")
    sp.set_defaults(fn=cmd_snapshot)

    bp = sub.add_parser("bench", help="benchmarks (print figures, write JSON)")
    bsub = bp.add_subparsers(dest="bench", required=True)
    bs = bsub.add_parser("sim", help="simulated RGB-D rate and real-time factor")
    bs.add_argument("--backend", default="pybullet")
    bs.add_argument("--door-seed", type=int, default=0)
    bs.add_argument("--frames", type=int, default=30, help="frames per resolution")
    bs.add_argument("--sim-seconds", type=float, default=5.0, help="length of the real-time-factor run")
    bs.add_argument("--json", help="write the figures here")
    bs.set_defaults(fn=cmd_bench)
    bc = bsub.add_parser("control", help="whole-body QP solve time (PlaCo vs OSQP) and the control tick")
    bc.add_argument("--backend", default="pybullet")
    bc.add_argument("--profile", default="romeo")
    bc.add_argument("--seed", type=int, default=0)
    bc.add_argument("--solves", type=int, default=2000, help="QP solves per solver")
    bc.add_argument("--ticks", type=int, default=500, help="control ticks on the backend")
    bc.add_argument("--json", help="write the figures here")
    bc.set_defaults(fn=cmd_bench_control)
    br = bsub.add_parser("record", help="recording's cost per control tick, and file size")
    br.add_argument("--backend", default="pybullet")
    br.add_argument("--seed", type=int, default=0)
    br.add_argument("--seconds", type=float, default=80.0, help="simulated seconds of the loop, all blocks")
    br.add_argument("--block", type=float, default=1.0, help="simulated seconds per block, recorded or not")
    br.add_argument("--camera-hz", type=float, default=15.0)
    br.add_argument("--repeats", type=int, default=3, help="timed replays of the episode")
    br.add_argument("--door-seed", type=int, default=109, help="the door episode recorded and replayed")
    br.add_argument("--json", help="write the figures here")
    br.set_defaults(fn=cmd_bench_record)

    bpl = bsub.add_parser("plane", help="the door plane's RANSAC against open3d's: time, accuracy, repeatability")
    bpl.add_argument("--views", type=int, default=20, help="door views (each a random door in PyBullet)")
    bpl.add_argument("--repeats", type=int, default=10, help="searches per view and method, interleaved")
    bpl.add_argument("--busy", type=int, default=2, help="threads keeping the machine busy meanwhile")
    bpl.add_argument("--seed", type=int, default=0)
    bpl.add_argument("--json", help="write the figures here")
    bpl.set_defaults(fn=cmd_bench_plane)

    ip = sub.add_parser("inspect", help="summary of an MCAP recording (channels, counts, metadata, drops)")
    ip.add_argument("file")
    ip.add_argument("--json", help="also write the summary here")
    ip.set_defaults(fn=cmd_inspect)

    rp = sub.add_parser("replay", help="re-run the recorded app on its recording; --check exits 1 where it departs")
    from romeo_sdk.cli.replay import add_arguments as replay_arguments

    replay_arguments(rp)
    rp.set_defaults(fn=cmd_replay)

    fp = sub.add_parser("diff", help="are two runs the same, bit for bit? two recordings, or two result JSONs")
    from romeo_sdk.cli.diff import add_arguments as diff_arguments

    diff_arguments(fp)
    fp.set_defaults(fn=cmd_diff)

    ep = sub.add_parser("eval", help="evaluations against simulator ground truth (print a table, write JSON + PNG)")
    esub = ep.add_subparsers(dest="eval", required=True)
    pe = esub.add_parser("perception", help="handle localization on random rendered door views")
    pe.add_argument("--views", type=int, default=100, help="number of views (each a new random door)")
    pe.add_argument("--seed", type=int, default=0)
    pe.add_argument("--method", choices=["ours", "seed", "both"], default="ours",
                    help="ours, the 2017 seed pipeline, or both side by side on the same frames")
    pe.add_argument("--noise", choices=["sr300", "none"], default="sr300", help="depth noise model")
    pe.add_argument("--frames", type=int, default=5, help="frames per view (first detection, then tracking)")
    pe.add_argument("--handles", help="folder of mesh-handle folders (default: ../shared/handles or $ROMEO_HANDLES)")
    pe.add_argument("--only", choices=["plain", "hand", "no_handle"],
                    help="sample one kind of view only (default: 70%% plain, 20%% hand, 10%% no handle)")
    pe.add_argument("--json", default="out/eval_perception.json", help="write the figures here")
    pe.add_argument("--png", help="report image (default: next to the JSON)")
    pe.set_defaults(fn=cmd_eval_perception)
    de = esub.add_parser("door", help="the door app on N random doors, judged from ground truth (JSON + PNG)")
    de.add_argument("--doors", type=int, default=20)
    de.add_argument("--seed", type=int, default=0)
    de.add_argument("--workers", type=int, default=2, help="parallel processes")
    de.add_argument("--mode", choices=["ours", "seed", "both"], default="ours",
                    help="the app, the 2017 recipe, or both on the same doors")
    de.add_argument("--close", action="store_true", help="also close each door and judge that")
    de.add_argument("--handles", help="folder of mesh-handle folders (default: ../shared/handles or $ROMEO_HANDLES)")
    de.add_argument("--json", default="out/eval_door.json")
    de.set_defaults(fn=cmd_eval_door)
    se = esub.add_parser("servo", help="PBVS convergence from random starts to random handle offsets")
    se.add_argument("--starts", type=int, default=50)
    se.add_argument("--seed", type=int, default=0)
    se.add_argument("--timeout", type=float, default=5.0, help="simulated seconds per run")
    se.add_argument("--gain", type=float, nargs=3, default=[1.5, 0.12, 8.0], metavar=("L0", "LINF", "SLOPE"),
                    help="adaptive gain lambda(0), lambda(inf), lambda'(0) (default: 2017's 1.5 0.12 8)")
    se.add_argument("--json", default="out/eval_servo.json")
    se.set_defaults(fn=cmd_eval_servo)
    return ap


def cmd_inspect(args: argparse.Namespace) -> int:
    from romeo_sdk.recording.inspect import render, summarize

    summary = summarize(args.file)
    print(render(summary))
    if args.json:
        from romeo_sdk.figures import write_figures

        write_figures(args.json, summary.to_dict())
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from romeo_sdk.cli.replay import run

    return run(args)


def cmd_diff(args: argparse.Namespace) -> int:
    from romeo_sdk.cli.diff import run

    return run(args)


def cmd_bench_record(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_record import run_bench_record

    return run_bench_record(args)


def cmd_bench_plane(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_plane import run_bench_plane

    return run_bench_plane(args)


def cmd_bench_control(args: argparse.Namespace) -> int:
    from romeo_sdk.bench_control import run_bench_control

    return run_bench_control(args)


def cmd_eval_servo(args: argparse.Namespace) -> int:
    from romeo_sdk.evaluation.servo_eval import run_servo_eval

    return run_servo_eval(args)


def cmd_door(args: argparse.Namespace) -> int:
    from apps.door_opening.cli import run

    return run(args)


def cmd_eval_door(args: argparse.Namespace) -> int:
    from romeo_sdk.evaluation.door_eval import run_door_eval

    return run_door_eval(args)


def cmd_eval_perception(args: argparse.Namespace) -> int:
    from romeo_sdk.evaluation.perception_eval import run_perception_eval

    return run_perception_eval(args)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args) or 0)
    except RomeoError as e:
        print(f"romeo: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("romeo: interrupted; the robot was stopped", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["build_parser", "main"]
