"""``romeo bench record``: what recording costs the control loop, and how big files get.

A 100 Hz arm loop with the camera read at 15 Hz (VGA) runs on PyBullet as fast
as it can, recorded in alternate blocks of ``--block`` seconds (off, on, on,
off, ...: recording paused and resumed in the same process). ``tick_overhead_pct``
is the median over adjacent block pairs of the wall time per tick recorded
against not (rendering included in both, so it is the share of a real tick that
recording adds). Why blocks of one run rather than separate runs: two runs of
the same seeded loop differed by up to 8 % on this machine, more than the
effect; adjacent blocks share the process, its memory layout and the machine's
moment. ``mb_per_min`` is the file size per minute of recorded time.

``replay_speed_x``: one door episode (``--door-seed``; open then close, the
app's whole job) is run on PyBullet with recording on, then the door app re-runs
on its recording (``replay:``) in the same process, so imports are warm and
only the episode is timed, the recording's loading and the controller's model
included. It is the recording's duration over the re-run's wall time (median of
``--repeats``); the live episode's wall time is the baseline beside it.
``replay_speed_x_open_only`` is the same for the opening alone, which has less
waiting in it. ``--episodes open`` times only that one (a quick check of the
figures; the suite uses it), ``--episodes open_close`` only the headline.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from romeo_sdk.figures import write_figures


def _tick_blocks(args, path: Path, bar) -> tuple[list[float], list[bool], int]:
    """One seeded loop, recorded in alternate blocks: wall time per tick of each block, and whether
    it was recorded. Adjacent blocks of one process compare like with like: the machine's drift and
    a process's own luck (memory layout, the scene's render cost) are the same for both."""
    from romeo_sdk.registry import open_robot
    from romeo_sdk.world.door_spec import DoorSpec

    per_block = max(1, round(args.block / 0.01))
    blocks = max(2, round(args.seconds / args.block))
    walls, recorded = [], []
    with open_robot(args.backend, world=DoorSpec.random(args.seed), seed=args.seed, record=path) as robot:
        arm, cam, clock, tap = robot.right_arm, robot.camera, robot.clock, robot.hardware
        cam.set_resolution("vga")
        every = round(100 / args.camera_hz)
        elbow = arm.joint_names.index("RElbowYaw")
        i = 0
        for b in range(blocks + 1):  # block 0 warms up (first renders, caches) and is not counted
            # off, on, on, off, off, on, ...: each pair's order alternates, so a trend cancels out
            tap.enabled = b > 0 and ((b - 1) % 4) in (1, 2)
            t0 = time.perf_counter()
            for _ in range(per_block):
                v = np.zeros(len(arm.joint_names))
                v[elbow] = 0.2 * np.sin(i / 50)
                arm.command_velocities(v)
                if i % every == 0:
                    cam.read()
                clock.sleep(0.01)
                i += 1
            if b > 0:
                walls.append((time.perf_counter() - t0) / per_block)
                recorded.append(tap.enabled)
            bar.update(1)
    return walls, recorded, robot.hardware.stats.dropped


def _replay_speed(args, tmp: str, close: bool) -> dict:
    from romeo_sdk.app_plugins import load_app
    from romeo_sdk.recording.reader import Recording
    from romeo_sdk.registry import open_robot
    from romeo_sdk.world.door_spec import DoorSpec

    run = load_app(args.app).episode({"close": "true" if close else "false"}, {})
    path = Path(tmp) / f"episode_{int(close)}.mcap"
    spec = DoorSpec.random(args.door_seed)
    w0 = time.perf_counter()
    with open_robot(args.backend, world=spec, seed=args.door_seed, record=path) as robot:
        live = run(robot)
    live_wall = time.perf_counter() - w0
    duration = Recording.load(path).duration_s
    walls, same = [], True
    for _ in range(args.repeats):
        w0 = time.perf_counter()
        with open_robot(f"replay:{path}") as robot:
            run(robot)
        walls.append(time.perf_counter() - w0)
        same = same and robot.hardware.replay_report().ok
    wall = float(np.median(walls))
    return {"speed_x": duration / wall, "wall_s": wall, "walls_s": walls, "recorded_s": duration,
            "live_wall_s": live_wall, "vs_live_x": live_wall / wall, "bit_exact": same, "success": live.ok}


# which door episodes ``--episodes`` replays: the app's whole job, the opening alone, or both
EPISODES = {"both": ("open_close", "open"), "open_close": ("open_close",), "open": ("open",)}


def _ci90(ratios: list[float]) -> list[float]:
    rng = np.random.default_rng(0)
    r = np.asarray(ratios, float)
    medians = [np.median(rng.choice(r, len(r))) for _ in range(2000)]
    return [100 * (float(x) - 1) for x in np.percentile(medians, [5, 95])]


def run_bench_record(args) -> int:
    from tqdm import tqdm

    blocks = max(2, round(args.seconds / args.block))
    total = blocks + 1 + len(EPISODES[args.episodes])
    with tempfile.TemporaryDirectory() as tmp, tqdm(total=total, desc="record benchmark", unit="block",
                                                    file=sys.stderr) as bar:
        path = Path(tmp) / "bench.mcap"
        walls, recorded, dropped = _tick_blocks(args, path, bar)
        size = path.stat().st_size
        bar.set_description("replay benchmark")
        replays = {}
        for name in EPISODES[args.episodes]:
            replays[name] = _replay_speed(args, tmp, name == "open_close")
            bar.update(1)
    # consecutive blocks pair up (off-on, on-off, ...); the median of the pairs' ratios is the figure
    ratios = []
    for k in range(0, len(walls) - 1, 2):
        on_w, off_w = (walls[k], walls[k + 1]) if recorded[k] else (walls[k + 1], walls[k])
        ratios.append(on_w / off_w)
    offs = [w for w, r in zip(walls, recorded, strict=True) if not r]
    ons = [w for w, r in zip(walls, recorded, strict=True) if r]
    recorded_s = len(ons) * args.block
    off, on = float(np.median(offs)), float(np.median(ons))
    out = {"seconds": args.seconds, "block_s": args.block, "camera_hz": args.camera_hz, "repeats": args.repeats,
           "tick_ms_recording_off": 1000 * off, "tick_ms_recording_on": 1000 * on,
           "tick_overhead_pct": 100 * (float(np.median(ratios)) - 1),
           "tick_overhead_pct_per_pair": [100 * (x - 1) for x in ratios],
           # how far the median could be off on this machine: a bootstrap over the pairs (seeded)
           "tick_overhead_pct_ci90": _ci90(ratios),
           "tick_overhead_pct_of_means": 100 * (float(np.mean(ons)) / float(np.mean(offs)) - 1),
           "mb_per_min": size / 1e6 / recorded_s * 60,
           "dropped_messages": dropped,
           # the app's whole episode (open, then close) is the headline; opening alone is beside it
           "replay_speed_x": replays.get("open_close", {}).get("speed_x"),
           "replay_speed_x_open_only": replays.get("open", {}).get("speed_x"),
           "replay_bit_exact": all(r["bit_exact"] for r in replays.values()),
           "episode_door_seed": args.door_seed, "replay_episodes": replays}
    print(f"tick with recording off {out['tick_ms_recording_off']:.2f} ms, on {out['tick_ms_recording_on']:.2f} ms: "
          f"overhead {out['tick_overhead_pct']:+.1f} % (median of {len(ratios)} adjacent block pairs of "
          f"{args.block:g} s, 90 % interval {out['tick_overhead_pct_ci90'][0]:+.1f} to "
          f"{out['tick_overhead_pct_ci90'][1]:+.1f} %; of the means {out['tick_overhead_pct_of_means']:+.1f} %)   "
          f"[target <= 5 %]")
    print(f"file size {out['mb_per_min']:.0f} MB per minute (VGA RGB-D at {args.camera_hz:g} Hz, depth 32FC1, "
          f"zstd chunks); dropped {dropped}")
    for name, r in replays.items():
        label = "replay_speed_x" if name == "open_close" else "replay_speed_x_open_only"
        print(f"replay of door {args.door_seed} ({name.replace('_', ' + ')}, {r['recorded_s']:.1f} s recorded) through "
              f"the app: {r['wall_s']:.2f} s wall, {label} {r['speed_x']:.1f}   [target >= 20]; live on PyBullet "
              f"{r['live_wall_s']:.1f} s ({r['vs_live_x']:.1f}x faster on replay); bit-exact: {r['bit_exact']}")
    if args.json:
        write_figures(args.json, out)
    return 0
