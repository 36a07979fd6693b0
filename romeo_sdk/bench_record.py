"""``romeo bench record``: what recording costs the control loop, and how big files get.

The same seeded run twice, recording off then on: a 100 Hz arm loop with the
camera read at 15 Hz (VGA). ``tick_overhead_pct`` compares the wall time per
tick of the two runs (rendering included in both, so it is the share of a real
tick that recording adds); ``mb_per_min`` is the file size per minute of
recorded time. Replay speed needs the replay backend (not built yet).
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


def run_bench_record(args) -> int:
    from tqdm import tqdm

    # off and on runs alternate, and the median of the pairs' ratios is reported: this machine's
    # load drifts by more than the effect being measured
    offs, ons, ratios = [], [], []
    with tempfile.TemporaryDirectory() as tmp, tqdm(total=2 * args.repeats, desc="record benchmark", unit="run",
                                                    file=sys.stderr) as bar:
        path = Path(tmp) / "bench.mcap"
        for _ in range(args.repeats):
            off, _ = _run(args, None)
            bar.update(1)
            on, dropped = _run(args, path)
            bar.update(1)
            offs.append(off)
            ons.append(on)
            ratios.append(on / off)
        size = path.stat().st_size
    off, on = float(np.median(offs)), float(np.median(ons))
    out = {"seconds": args.seconds, "camera_hz": args.camera_hz, "repeats": args.repeats,
           "tick_ms_recording_off": 1000 * off, "tick_ms_recording_on": 1000 * on,
           "tick_overhead_pct": 100 * (float(np.median(ratios)) - 1),
           "tick_overhead_pct_per_pair": [100 * (x - 1) for x in ratios],
           "mb_per_min": size / 1e6 / args.seconds * 60,
           "dropped_messages": dropped, "replay_speed_x": None,
           "replay_note": "the replay backend is not built yet"}
    print(f"tick with recording off {out['tick_ms_recording_off']:.2f} ms, on {out['tick_ms_recording_on']:.2f} ms: "
          f"overhead {out['tick_overhead_pct']:+.1f} % (median of {args.repeats} pairs)   [target <= 5 %]")
    print(f"file size {out['mb_per_min']:.0f} MB per minute (VGA RGB-D at {args.camera_hz:g} Hz, depth 32FC1, zstd); "
          f"dropped {dropped}")
    print("replay_speed_x: not measured (no replay backend yet)")
    if args.json:
        write_figures(args.json, out)
    return 0
