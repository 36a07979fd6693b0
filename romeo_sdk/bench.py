"""``romeo bench sim``: simulated RGB-D rates and the real-time factor, with same-run baselines.

Wall-clock time is read here, in the benchmark, never in control logic.
Baselines measured in the same run (these machines are noisy):
- the first render path listed (TinyRenderer by default): every other path's
  rates are also given as a ratio to its rates;
- ``realtime_factor_no_camera``: the same 100 Hz control loop without the camera,
  so ``camera_cost_ratio_<path>`` says how much of the loop the camera takes;
- ``render_ms_empty_<path>``: a QVGA render with nothing in view, the path's
  fixed cost per frame.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
from tqdm import tqdm

from romeo_sdk.figures import print_figures, write_figures


def _rates(robot, resolution: str, frames: int) -> float:
    cam = robot.camera
    cam.set_resolution(resolution)
    times = []
    for _ in tqdm(range(frames), desc=f"rendering {resolution}", file=sys.stderr, leave=False):
        robot.clock.sleep(robot.profile.control.tick)  # a new sim state, so no cached frame
        t0 = time.perf_counter()
        cam.read()
        times.append(time.perf_counter() - t0)
    return 1.0 / statistics.median(times)


def _control_loop(robot, seconds: float, camera_hz: float | None) -> float:
    """A 100 Hz loop: read the arm, command a gentle sinusoid, sleep one tick;
    optionally read the QVGA camera at ``camera_hz`` on the backend clock."""
    arm, clock, tick = robot.right_arm, robot.clock, robot.profile.control.tick
    robot.camera.set_resolution("qvga")
    n = len(arm.joint_names)
    t_start = clock.now()
    next_frame = t_start
    steps = round(seconds / tick)
    w0 = time.perf_counter()
    label = "control loop + camera" if camera_hz else "control loop only"
    for i in tqdm(range(steps), desc=label, file=sys.stderr, leave=False):
        arm.state()
        v = np.zeros(n)
        v[0] = 0.3 * math.sin(2 * math.pi * 0.5 * i * tick)
        arm.command_velocities(v)
        if camera_hz and clock.now() >= next_frame - 1e-9:
            robot.camera.read()
            next_frame += 1.0 / camera_hz
        clock.sleep(tick)
    wall = time.perf_counter() - w0
    arm.stop()
    return (clock.now() - t_start) / wall


def _aim_and_ready(robot, spec) -> bool:
    """Head on the handle, arm in its ready posture, as an app looking at the door has them;
    returns whether the hand is in the image (the claim "robot in view")."""
    from romeo_sdk.control.aim import head_toward
    from romeo_sdk.control.posture import drive_to

    prof = robot.profile
    spec_arm = prof.arm_on(spec.robot.shoulder)  # the arm the door's placement is for
    arm = robot.arms[spec_arm.name]
    gt = robot.ground_truth
    if gt is not None:
        robot.head.set_targets(head_toward(robot, gt.T_base_handle()[:3, 3]), speed=0.6)
    drive_to(arm, robot.clock, prof.posture(spec_arm.posture_name("ready"), arm.joint_names), timeout=2.5)
    robot.clock.sleep(0.5)
    frame = robot.camera.read()
    if gt is None:
        return False
    p = np.linalg.inv(frame.T_base_camera) @ gt.T_base_hand(spec_arm.name)[:, 3]
    k = frame.intrinsics
    if p[2] <= 0:
        return False
    u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
    return bool(0 <= u < k.width and 0 <= v < k.height)


def _measure_path(uri: str, spec, args: argparse.Namespace, no_camera: bool) -> dict[str, float | str]:
    from romeo_sdk.registry import open_robot

    out: dict[str, float | str] = {}
    with open_robot(uri, world=spec, seed=0) as robot:
        out["robot_hand_in_view"] = str(_aim_and_ready(robot, spec))
        out["rgbd_hz_vga"] = _rates(robot, "vga", args.frames)
        out["rgbd_hz_qvga"] = _rates(robot, "qvga", args.frames)
        out["realtime_factor"] = _control_loop(robot, args.sim_seconds, camera_hz=15.0)
        if no_camera:
            out["realtime_factor_no_camera"] = _control_loop(robot, args.sim_seconds, camera_hz=None)
        hw = robot.hardware
        if hasattr(hw, "render_empty_ms"):
            out["render_ms_empty_qvga"] = hw.render_empty_ms("qvga")
        step = hw.clock_step
        out["physics_hz"] = 1.0 / step if step else float("nan")
    return out


def run_bench(args: argparse.Namespace) -> int:
    """Each render path in turn on the same door; the first path listed is the baseline of the ratios."""
    from romeo_sdk.registry import with_query
    from romeo_sdk.world.door_spec import DoorSpec

    spec = DoorSpec.random(args.door_seed)
    renderers = [r for r in (args.renderers or "").split(",") if r] if args.backend.startswith("pybullet") else []
    paths = [(r, with_query(args.backend, renderer=r)) for r in renderers] or [("", args.backend)]
    out: dict[str, float | str] = {"backend": args.backend, "render_paths": ",".join(r for r, _ in paths)}
    per_path = {}
    for i, (name, uri) in enumerate(paths):
        print(f"[bench] render path {name or uri}: {uri}", file=sys.stderr)
        per_path[name] = fig = _measure_path(uri, spec, args, no_camera=i == 0)
        if "realtime_factor_no_camera" in fig:
            out["realtime_factor_no_camera"] = fig.pop("realtime_factor_no_camera")
        out.update({f"{k}_{name}" if name else k: v for k, v in fig.items()})
    base = paths[0][0]
    for name, fig in per_path.items():
        if name and name != base:
            for res in ("qvga", "vga"):
                out[f"rgbd_speedup_{res}_{name}"] = fig[f"rgbd_hz_{res}"] / per_path[base][f"rgbd_hz_{res}"]
    for name, fig in per_path.items():
        key = f"camera_cost_ratio_{name}" if name else "camera_cost_ratio"
        out[key] = 1 - fig["realtime_factor"] / out["realtime_factor_no_camera"]
    print_figures(out)
    if args.json:
        write_figures(args.json, out, indent=2)
    return 0
