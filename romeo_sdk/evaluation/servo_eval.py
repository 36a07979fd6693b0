"""``romeo eval servo``: PBVS from random reachable starts to random handle offsets.

Per start: a random door, a goal ``handle ∘ offset`` (10-17 cm in front of the
grip, the hand held as in the ready posture, turned up to ~15 deg), and the arm
teleported (by IK) to a hand pose 4-10 cm and up to 15 deg from it; starts or
goals the IK cannot reach are left out and counted. Three runs of the same
start:

- ``truth``: the hand pose from the simulator, no joint offsets, to 1 mm / 1 deg;
- ``fk_with_offsets``: the hand pose from forward kinematics while the encoders
  carry a seeded +-2 deg bias, judged on the true hand to 5 mm / 2 deg;
- ``visual``: the same biased encoders, but the hand pose from the wrist marker
  seen by the head camera (VGA, 10 Hz of simulated time, aimed at the goal),
  judged on the true hand to 5 mm / 2 deg.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from romeo_sdk.control.motion import MoveReport
from romeo_sdk.errors import PerceptionInputError, RomeoError
from romeo_sdk.figures import write_figures
from romeo_sdk.geometry import make_T, pose_error, so3_exp


def _sample(seed: int, index: int):
    from romeo_sdk.world.door_spec import DoorSpec, RobotPlacement

    rng = np.random.default_rng([seed, index])
    vseed = int(rng.integers(0, 2**31 - 1))
    spec = DoorSpec.random(vseed)
    # PBVS is measured where its figures were first taken: the robot straight in front of the handle
    # (the door app's placements, beside the swing, came later and would move the goalposts)
    spec.robot = RobotPlacement(forward=float(rng.uniform(0.33, 0.40)), lateral=float(rng.uniform(-0.04, 0.04)),
                                yaw=float(rng.uniform(-8, 8)) * math.pi / 180)
    # offset in the handle frame (x lever, z out of the door): in front of the grip
    p = np.array([rng.uniform(0.02, 0.07), rng.uniform(-0.03, 0.03), rng.uniform(0.10, 0.17)])
    return vseed, spec, p, rng


def _goal(robot, gt, p_offset: np.ndarray, rng) -> np.ndarray:
    """``handle ∘ offset`` with the hand held as in the ready posture, turned up to ~15 deg."""
    from romeo_sdk.control.ik import KinematicIK

    prof = robot.profile
    arm = next(iter(prof.arms.values()))
    ik = KinematicIK(robot.model)
    ik.set({**prof.postures.get("rest", {}), **prof.postures["ready"]})
    R_ready = ik.T_base(arm.tip_frame)[:3, :3]
    T_bh = gt.T_base_handle()
    return make_T(so3_exp(rng.normal(size=3) * math.radians(8)) @ R_ready, T_bh[:3, :3] @ p_offset + T_bh[:3, 3])


def run_start(seed: int, index: int, mode: str, timeout: float = 5.0,
              gain: tuple[float, float, float] = (1.5, 0.12, 8.0)) -> dict:
    from romeo_sdk.control.ik import KinematicIK
    from romeo_sdk.control.motion import ArmLoop
    from romeo_sdk.control.pbvs import AdaptiveGain, PBVSConfig, servo
    from romeo_sdk.registry import open_robot

    vseed, spec, p_off, rng = _sample(seed, index)
    uri = "pybullet" if mode == "truth" else "pybullet?joint_offsets=1"
    with open_robot(uri, world=spec, seed=vseed) as robot:
        gt = robot.ground_truth
        prof = robot.profile
        arm = prof.arms["right_arm"]
        ready = prof.postures["ready"]
        T_goal = _goal(robot, gt, p_off, rng)
        # the start: the hand 4-10 cm and up to 15 deg from the goal, where an approach move
        # leaves it (PBVS is the final approach, as in 2017), posed by IK from the ready posture
        d = rng.normal(size=3)
        d *= rng.uniform(0.04, 0.10) / np.linalg.norm(d)
        w = rng.normal(size=3)
        w *= math.radians(rng.uniform(0, 15)) / np.linalg.norm(w)
        T_start = make_T(so3_exp(w) @ T_goal[:3, :3], T_goal[:3, 3] + d)
        joints = (*arm.joints, *arm.whole_body_joints)
        ik = KinematicIK(robot.model)
        ik.set({**prof.postures.get("rest", {}), **ready})
        ik.reach(arm.tip_frame, joints, T_start, rot_weight=1.0, iterations=400)
        start_err = sum(pose_error(ik.T_base(arm.tip_frame), T_start) * np.array([1.0, 0.05]))
        q0 = ik.positions(joints)
        ik.reach(arm.tip_frame, joints, T_goal, rot_weight=1.0, iterations=400)
        reach = max(start_err, sum(pose_error(ik.T_base(arm.tip_frame), T_goal) * np.array([1.0, 0.05])))
        gt.set_joint_positions(q0)
        hand = gt.T_base_hand if mode == "truth" else None
        loop = ArmLoop(robot, hand_pose=hand)
        visual = None
        if mode == "visual":
            from romeo_sdk.parts.camera import T_frame_optical
            from romeo_sdk.perception.marker import VisualHandPose

            # the head looks between hand and goal (as the door app's gaze would); the marker takes over
            cam = next(iter(prof.cameras.values()))
            head = next(iter(prof.heads.values()))
            ik.set(q0)
            target = (gt.T_base_hand()[:3, 3] + T_goal[:3, 3]) / 2  # start and goal both in view
            ik.aim(cam.frame, T_frame_optical(cam), head.aim_joints, target)
            gt.set_joint_positions(ik.positions(head.aim_joints))
            visual = VisualHandPose(robot, loop, fk_until_seen=True)
            loop.hand_pose = visual
        # judged on the true hand: 1 mm / 1 deg on truth, 5 mm / 2 deg otherwise; the servo
        # itself aims tighter (2 mm / 1 deg) so a measurement's own error has room
        tol = (0.001, math.radians(1.0)) if mode == "truth" else (0.005, math.radians(2.0))
        aim = tol if mode == "truth" else (0.002, math.radians(1.0))
        cfg = PBVSConfig(gain=AdaptiveGain(*gain), tol_position=aim[0], tol_rotation=aim[1], timeout=timeout)
        try:
            rep = servo(loop, T_goal, cfg)
        except PerceptionInputError as e:
            rep = MoveReport("no_marker", 0.0, float("nan"), float("nan"), reason=str(e))
            robot.right_arm.stop()
        pe, oe = pose_error(gt.T_base_hand(), T_goal)  # judged on the true hand
        est_err = pose_error(loop.T_base_hand(), gt.T_base_hand()) if rep.outcome != "no_marker" else (None, None)
        return {"index": index, "seed": vseed, "mode": mode, "ik_reach_error_m": reach,
                "reachable": bool(reach < 0.002), "outcome": rep.outcome, "time_s": rep.duration_s,
                "true_position_error_m": pe, "true_rotation_error_deg": math.degrees(oe),
                # converged: the servo settled (reached its aim, or stopped making progress) in time,
                # with the true hand within the tolerance
                "converged": bool(pe <= tol[0] and oe <= tol[1] and rep.outcome in ("reached", "unreachable")),
                "reason": rep.reason,
                "hand_estimate_error_mm": None if est_err[0] is None else 1000 * est_err[0],
                "marker_detections": visual.detections if visual else None,
                "marker_misses": visual.misses if visual else None}


def run_servo_eval(args) -> int:
    from tqdm import tqdm

    if args.starts < 1:
        raise RomeoError("--starts must be at least 1")
    modes = ["truth", "fk_with_offsets", "visual"]
    rows: list[dict] = []
    with tqdm(total=args.starts * len(modes), desc="servo runs", unit="run", file=sys.stderr) as bar:
        for i in range(args.starts):
            for m in modes:
                rows.append(run_start(args.seed, i, m, args.timeout, tuple(args.gain)))
                bar.update(1)
    out: dict = {"starts": args.starts, "seed": args.seed, "timeout_s": args.timeout,
                 "gain": {"at_zero": args.gain[0], "at_infinity": args.gain[1], "slope_at_zero": args.gain[2]}}
    for m in modes:
        sel = [r for r in rows if r["mode"] == m and r["reachable"]]
        conv = [r for r in sel if r["converged"]]
        out[f"converged_rate_{m}"] = len(conv) / len(sel) if sel else None
        out[f"time_to_converge_s_median_{m}"] = float(np.median([r["time_s"] for r in conv])) if conv else None
        out[f"true_position_error_mm_median_{m}"] = 1000 * float(np.median([r["true_position_error_m"]
                                                                             for r in sel])) if sel else None
    out["converged_rate_truth"] = out.pop("converged_rate_truth")
    out["time_to_converge_s_median"] = out.pop("time_to_converge_s_median_truth")
    out["unreachable_starts"] = sum(1 for r in rows if r["mode"] == "truth" and not r["reachable"])
    vis = [r for r in rows if r["mode"] == "visual" and r["reachable"]]
    seen = [r for r in vis if r["marker_detections"]]
    out["visual_marker_unseen_at_start"] = len(vis) - len(seen)
    out["converged_rate_visual_when_seen"] = (sum(r["converged"] for r in seen) / len(seen)) if seen else None
    out["runs"] = rows
    print(f"{'figure':36s}{'value':>10s}{'target':>12s}")
    for k, tgt in (("converged_rate_truth", ">= 0.99"), ("time_to_converge_s_median", ""),
                   ("converged_rate_fk_with_offsets", ""), ("converged_rate_visual", ">= 0.95")):
        v = out.get(k)
        print(f"{k:36s}{'-' if v is None else f'{v:.3f}':>10s}{tgt:>12s}")
    when_seen = out["converged_rate_visual_when_seen"]
    print(f"starts the IK could not reach (left out): {out['unreachable_starts']}; visual starts with the "
          f"marker out of the head camera's reach: {out['visual_marker_unseen_at_start']} (rate when seen: "
          f"{'-' if when_seen is None else format(when_seen, '.3f')})")
    fails = [r for r in rows if r["reachable"] and not r["converged"]]
    for r in fails[:10]:
        print(f"  not converged: start {r['index']} {r['mode']}: {r['outcome']}, "
              f"{1000 * r['true_position_error_m']:.1f} mm / {r['true_rotation_error_deg']:.1f} deg {r['reason']}")
    if args.json:
        write_figures(args.json, out)
    return 0
