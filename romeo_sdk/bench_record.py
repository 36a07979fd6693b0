"""``romeo bench record``: what recording costs the control loop, and how big files get.

The same seeded run twice, recording off then on: a 100 Hz arm loop with the
camera read at 15 Hz (VGA). ``tick_overhead_pct`` compares the wall time per
tick of the two runs (rendering included in both, so it is the share of a real
tick that recording adds); ``mb_per_min`` is the file size per minute of
recorded time.

``replay_speed_x``: one door episode (``--door-seed``; open then close, the
app's whole job) is run on PyBullet with recording on, then the door app re-runs
on its recording (``replay:``) in the same process, so imports are warm and
only the episode is timed, the recording's loading and the controller's model
included. It is the recording's duration over the re-run's wall time (median of
``--repeats``); the live episode's wall time is the baseline beside it.
``replay_speed_x_open_only`` is the same for the opening alone, which has less
waiting in it.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from romeo_sdk.figures import write_figures


def _run(args, record: Path | None) -> tuple[float, int]:
    from romeo_sdk.registry import open_robot
    from romeo_sdk.world.door_spec import DoorSpec

    ticks = round(args.seconds / 0.01)
    with open_robot(args.backend, world=DoorSpec.random(args.seed), seed=args.seed, record=record) as robot:
        arm, cam, clock = robot.right_arm, robot.camera, robot.clock
        cam.set_resolution("vga")
        every = round(100 / args.camera_hz)
        t0 = time.perf_counter()
        for i in range(ticks):
            v = np.zeros(len(arm.joint_names))
            v[arm.joint_names.index("RElbowYaw")] = 0.2 * np.sin(i / 50)
            arm.command_velocities(v)
            if i % every == 0:
                cam.read()
            clock.sleep(0.01)
        wall = time.perf_counter() - t0
    dropped = robot.hardware.stats.dropped if record is not None else 0
    return wall / ticks, dropped


def _replay_speed(args, tmp: str, close: bool) -> dict:
    from apps.door_opening import DoorOpeningApp
    from romeo_sdk.recording.reader import Recording
    from romeo_sdk.registry import open_robot
    from romeo_sdk.world.door_spec import DoorSpec

    path = Path(tmp) / f"episode_{int(close)}.mcap"
    spec = DoorSpec.random(args.door_seed)
    w0 = time.perf_counter()
    with open_robot(args.backend, world=spec, seed=args.door_seed, record=path) as robot:
        live = DoorOpeningApp(robot).run(close=close)
    live_wall = time.perf_counter() - w0
    duration = Recording.load(path).duration_s
    walls, same = [], True
    for _ in range(args.repeats):
        w0 = time.perf_counter()
        with open_robot(f"replay:{path}") as robot:
            DoorOpeningApp(robot).run(close=close)
        walls.append(time.perf_counter() - w0)
        same = same and robot.hardware.replay_report().ok
    wall = float(np.median(walls))
    return {"speed_x": duration / wall, "wall_s": wall, "walls_s": walls, "recorded_s": duration,
            "live_wall_s": live_wall, "vs_live_x": live_wall / wall, "bit_exact": same,
            "success": bool(live.success and live.close_success is not False)}


def run_bench_record(args) -> int:
    from tqdm import tqdm

    # off and on runs alternate, and the median of the pairs' ratios is reported: this machine's
    # load drifts by more than the effect being measured
    offs, ons, ratios = [], [], []
    with tempfile.TemporaryDirectory() as tmp, tqdm(total=2 * args.repeats + 2, desc="record benchmark", unit="run",
                                                    file=sys.stderr) as bar:
        path = Path(tmp) / "bench.mcap"
        for i in range(args.repeats):
            # the order alternates (off-on, on-off, ...), so a drift in the machine's speed cancels out
            for record in ((None, path) if i % 2 == 0 else (path, None)):
                tick, n = _run(args, record)
                if record is None:
                    off = tick
                else:
                    on, dropped = tick, n
                bar.update(1)
            offs.append(off)
            ons.append(on)
            ratios.append(on / off)
        size = path.stat().st_size
        bar.set_description("replay benchmark")
        replays = {}
        for name, close in (("open_close", True), ("open", False)):
            replays[name] = _replay_speed(args, tmp, close)
            bar.update(1)
    off, on = float(np.median(offs)), float(np.median(ons))
    out = {"seconds": args.seconds, "camera_hz": args.camera_hz, "repeats": args.repeats,
           "tick_ms_recording_off": 1000 * off, "tick_ms_recording_on": 1000 * on,
           "tick_overhead_pct": 100 * (float(np.median(ratios)) - 1),
           "tick_overhead_pct_per_pair": [100 * (x - 1) for x in ratios],
           "mb_per_min": size / 1e6 / args.seconds * 60,
           "dropped_messages": dropped,
           # the app's whole episode (open, then close) is the headline; opening alone is beside it
           "replay_speed_x": replays["open_close"]["speed_x"], "replay_speed_x_open_only": replays["open"]["speed_x"],
           "replay_bit_exact": all(r["bit_exact"] for r in replays.values()),
           "episode_door_seed": args.door_seed, "replay_episodes": replays}
    print(f"tick with recording off {out['tick_ms_recording_off']:.2f} ms, on {out['tick_ms_recording_on']:.2f} ms: "
          f"overhead {out['tick_overhead_pct']:+.1f} % (median of {args.repeats} pairs)   [target <= 5 %]")
    print(f"file size {out['mb_per_min']:.0f} MB per minute (VGA RGB-D at {args.camera_hz:g} Hz, depth 32FC1, "
          f"lz4 chunks); dropped {dropped}")
    for name, r in replays.items():
        label = "replay_speed_x" if name == "open_close" else "replay_speed_x_open_only"
        print(f"replay of door {args.door_seed} ({name.replace('_', ' + ')}, {r['recorded_s']:.1f} s recorded) through "
              f"the app: {r['wall_s']:.2f} s wall, {label} {r['speed_x']:.1f}   [target >= 20]; live on PyBullet "
              f"{r['live_wall_s']:.1f} s ({r['vs_live_x']:.1f}x faster on replay); bit-exact: {r['bit_exact']}")
    if args.json:
        write_figures(args.json, out)
    return 0
