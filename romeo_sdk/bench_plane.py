"""``romeo bench plane``: the door plane's RANSAC against open3d's, on the same rendered door views.

Why this exists: the localizer's plane search was open3d's seeded
``segment_plane`` until it proved not to repeat on a busy machine (one cloud,
one seed, several planes), which made ``romeo replay --check`` depart at
random. Its replacement (``perception.plane.ransac_plane``) had to be as
accurate and not slower. This measures both in one run, on the clouds the
localizer sees (the first look at random doors in PyBullet, the head aimed a
little differently each time), against the simulator's door plane:

- ``time_ratio``: median seconds per search, ours over open3d's, the calls
  interleaved so both see the same machine;
- the angle and offset error of the door plane each one finds, refined as the
  localizer refines it;
- ``distinct_answers``: how many different answers repeated calls gave per
  view (1 is repeatable), with ``--busy`` threads loading the machine.

open3d is read here only, as the baseline.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from romeo_sdk.figures import print_figures, write_figures


def _open3d_planes(points: np.ndarray, threshold: float, iterations: int, seed: int):
    """The search as it was: open3d's seeded ``segment_plane``, up to ``MAX_PLANES`` planes."""
    import open3d as o3d

    from romeo_sdk.perception.plane import MAX_PLANES

    rest = points
    for _ in range(MAX_PLANES):
        if len(rest) < 50:
            return
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest))
        o3d.utility.random.seed(seed)
        model, inliers = pc.segment_plane(threshold, 3, iterations)
        if len(inliers) < 3:
            return
        n = np.asarray(model[:3], float)
        norm = float(np.linalg.norm(n))
        n, d = n / norm, float(model[3]) / norm
        if d < 0:
            n, d = -n, -d
        yield n, d, len(inliers)
        keep = np.ones(len(rest), bool)
        keep[np.asarray(inliers)] = False
        rest = rest[keep]


@dataclass
class DoorView:
    """A door as the localizer first sees it, and the simulator's answer (camera frame)."""

    points: np.ndarray  # sampled as the localizer samples them
    up: np.ndarray  # base z
    normal: np.ndarray  # the door's true normal, toward the robot
    d: float  # normal . p + d = 0 on the door face


def look_view(spec, seed: int = 0, head_offset: float = 0.0) -> DoorView:
    """The camera's view of ``spec`` in PyBullet, aimed at the handle with each head joint off by ``head_offset``."""
    from romeo_sdk.control.aim import head_toward
    from romeo_sdk.geometry import inv_T
    from romeo_sdk.perception.localizer import LocalizerConfig
    from romeo_sdk.perception.plane import sample_points
    from romeo_sdk.registry import open_robot

    with open_robot("pybullet", world=spec, seed=seed) as robot:
        look = head_toward(robot, robot.ground_truth.T_base_handle()[:3, 3])
        robot.head.set_targets({k: v + head_offset for k, v in look.items()}, speed=0.5)
        robot.clock.sleep(1.0)
        frame = robot.camera.read()
        T_cam_handle = inv_T(frame.T_base_camera) @ robot.ground_truth.T_base_handle()
    k = frame.intrinsics
    stride = max(1, round(math.sqrt(k.width * k.height / LocalizerConfig().plane_points)))
    normal = T_cam_handle[:3, 2]
    return DoorView(sample_points(frame.depth, k, stride), frame.T_base_camera[2, :3], normal,
                    -float(normal @ T_cam_handle[:3, 3]))


def _views(n: int, seed: int) -> list[DoorView]:
    from romeo_sdk.world.door_spec import DoorSpec

    rng = np.random.default_rng(seed)
    return [look_view(DoorSpec.random(seed * 1000 + i), i, float(rng.uniform(-0.12, 0.12)))
            for i in tqdm(range(n), desc="rendering door views", unit="view", file=sys.stderr)]


def _door(search, pts, up, cfg):
    """The localizer's door (the first vertical plane with support, refined), and the bits of every
    plane the search gave on the way: what a repeatable search must give every time."""
    from romeo_sdk.perception import plane

    need = max(50, int(cfg.min_plane_fraction * len(pts)))
    key = []
    for n, d, count in search(pts, cfg.plane_threshold, cfg.ransac_iterations, cfg.seed):
        key.append((n.tobytes(), d, count))
        if count < need:
            break
        if plane.is_vertical(n, up, cfg.max_door_tilt_deg):
            return plane.refine(pts, n, d, cfg.plane_threshold), tuple(key)
    return None, tuple(key)


def _busy(stop: threading.Event) -> None:
    a = np.random.default_rng(1).normal(size=(300, 300))
    end = time.monotonic() + 600.0
    while not stop.is_set() and time.monotonic() < end:
        a = np.tanh(a @ a.T / 300.0)


def run_bench_plane(args: argparse.Namespace) -> int:
    from romeo_sdk.errors import RomeoError
    from romeo_sdk.perception.localizer import LocalizerConfig
    from romeo_sdk.perception.plane import ransac_planes

    if args.views < 1 or args.repeats < 1:
        raise RomeoError("--views and --repeats must be at least 1")
    cfg = LocalizerConfig()
    views = _views(args.views, args.seed)
    methods = {"numpy": ransac_planes, "open3d": _open3d_planes}
    times: dict[str, list[float]] = {m: [] for m in methods}
    angle: dict[str, list[float]] = {m: [] for m in methods}
    offset: dict[str, list[float]] = {m: [] for m in methods}
    distinct: dict[str, list[int]] = {m: [] for m in methods}
    missed = dict.fromkeys(methods, 0)
    stop = threading.Event()
    busy = [threading.Thread(target=_busy, args=(stop,), daemon=True) for _ in range(args.busy)]
    for b in busy:
        b.start()
    try:
        for view in tqdm(views, desc="plane searches", unit="view", file=sys.stderr):
            pts, up, n_true, d_true = view.points, view.up, view.normal, view.d
            answers: dict[str, set] = {m: set() for m in methods}
            for _ in range(args.repeats):
                for m, search in methods.items():  # interleaved: both see the same moment of the machine
                    t0 = time.perf_counter()
                    _, key = _door(search, pts, up, cfg)
                    times[m].append(time.perf_counter() - t0)
                    answers[m].add(key)
            for m, search in methods.items():
                distinct[m].append(len(answers[m]))
                door, _ = _door(search, pts, up, cfg)
                if door is None:
                    missed[m] += 1
                    continue
                angle[m].append(math.degrees(math.acos(min(1.0, abs(float(door.normal @ n_true))))))
                offset[m].append(1000 * abs(abs(door.d) - abs(d_true)))
    finally:
        stop.set()
    out: dict = {"views": args.views, "repeats": args.repeats, "busy_threads": args.busy, "seed": args.seed}
    for m in methods:
        out[f"{m}_ms_median"] = 1000 * statistics.median(times[m])
        out[f"{m}_angle_error_deg_median"] = statistics.median(angle[m]) if angle[m] else math.nan
        out[f"{m}_angle_error_deg_max"] = max(angle[m]) if angle[m] else math.nan
        out[f"{m}_offset_error_mm_median"] = statistics.median(offset[m]) if offset[m] else math.nan
        out[f"{m}_door_missed"] = missed[m]
        out[f"{m}_views_not_repeatable"] = sum(c > 1 for c in distinct[m])
        out[f"{m}_distinct_answers_max"] = max(distinct[m])
    out["time_ratio"] = out["numpy_ms_median"] / out["open3d_ms_median"]
    print_figures(out)
    if args.json:
        write_figures(args.json, out, indent=2)
    return 0
