"""``romeo bench sim``: simulated RGB-D rates and the real-time factor, with same-run baselines.

Wall-clock time is read here, in the benchmark, never in control logic.
Baselines measured in the same run (these machines are noisy):
- ``realtime_factor_no_camera``: the same 100 Hz control loop without the camera,
  so ``camera_cost_ratio`` says how much of the loop the camera takes;
- ``render_ms_empty_qvga``: a QVGA render with the robot and door moved away,
  TinyRenderer's fixed cost per frame.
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


def run_bench(args: argparse.Namespace) -> int:
    from romeo_sdk.control.aim import head_toward
    from romeo_sdk.control.posture import drive_to
    from romeo_sdk.registry import open_robot
    from romeo_sdk.world.door_spec import DoorSpec

    spec = DoorSpec.random(args.door_seed)
    out: dict[str, float | str] = {}
    with open_robot(args.backend, world=spec, seed=0) as robot:
        prof = robot.profile
        spec_arm = prof.arm_on(spec.robot.shoulder)  # the arm the door's placement is for
        arm = robot.arms[spec_arm.name]
        gt = robot.ground_truth
        if gt is not None:  # the camera on the handle, as an app looking at the door would have it
            robot.head.set_targets(head_toward(robot, gt.T_base_handle()[:3, 3]), speed=0.6)
        drive_to(arm, robot.clock, prof.posture(spec_arm.posture_name("ready"), arm.joint_names), timeout=2.5)
        robot.clock.sleep(0.5)
        frame = robot.camera.read()
        hand_px = None
        gt = robot.ground_truth
        if gt is not None:  # check the claim "robot in view": project the hand into the image
            p = np.linalg.inv(frame.T_base_camera) @ gt.T_base_hand(spec_arm.name)[:, 3]
            k = frame.intrinsics
            if p[2] > 0:
                hand_px = (k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy)
        out["robot_hand_in_view"] = str(
            hand_px is not None and 0 <= hand_px[0] < frame.intrinsics.width
            and 0 <= hand_px[1] < frame.intrinsics.height)
        out["rgbd_hz_vga"] = _rates(robot, "vga", args.frames)
        out["rgbd_hz_qvga"] = _rates(robot, "qvga", args.frames)
        out["realtime_factor"] = _control_loop(robot, args.sim_seconds, camera_hz=15.0)
        out["realtime_factor_no_camera"] = _control_loop(robot, args.sim_seconds, camera_hz=None)
        out["camera_cost_ratio"] = 1 - out["realtime_factor"] / out["realtime_factor_no_camera"]
        hw = robot.hardware
        if hasattr(hw, "render_empty_ms"):
            out["render_ms_empty_qvga"] = hw.render_empty_ms("qvga")
    step = robot.hardware.clock_step
    out["physics_hz"] = 1.0 / step if step else float("nan")
    out["backend"] = args.backend
    print_figures(out)
    if args.json:
        write_figures(args.json, out, indent=2)
    return 0
