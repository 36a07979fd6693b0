"""``romeo bench control``: QP solve times (PlaCo, and the same step on qpsolvers/OSQP) and the
control tick on the PyBullet backend (read, solve, send; physics and rendering excluded)."""

from __future__ import annotations

import sys
import time

import numpy as np

from romeo_sdk.errors import RomeoError
from romeo_sdk.figures import write_figures


def _targets(wbc, rng, n: int) -> list[np.ndarray]:
    from romeo_sdk.geometry import so3_exp

    T0 = wbc.T_base_tip()
    out = []
    for _ in range(n):
        T = T0.copy()
        T[:3, 3] += rng.uniform(-0.08, 0.08, 3)
        T[:3, :3] = so3_exp(rng.uniform(-0.3, 0.3, 3)) @ T0[:3, :3]
        out.append(T)
    return out


def _solve_times(wbc, q0: np.ndarray, targets, rng) -> list[float]:
    times = []
    for T in targets:
        wbc.set_state(q0 + rng.uniform(-0.05, 0.05, len(q0)))
        res = wbc.step_pose(T)
        if not res.ok:
            raise RomeoError(f"benchmark QP failed: {res.reason}")
        times.append(res.solve_s)
    return times


def run_bench_control(args) -> int:
    from tqdm import tqdm

    from romeo_sdk.control.qp_osqp import arm_step_qp, solve_osqp
    from romeo_sdk.control.whole_body import ControllerConfig, WholeBodyController
    from romeo_sdk.geometry import so3_log
    from romeo_sdk.model import KinematicModel
    from romeo_sdk.profiles.profile import load_profile

    prof = load_profile(args.profile)
    model = KinematicModel(prof)
    rng = np.random.default_rng(args.seed)
    n = args.solves
    bar = tqdm(total=5, desc="control benchmark", unit="stage", file=sys.stderr)
    full = WholeBodyController(prof, model)
    bare = WholeBodyController(prof, model, config=ControllerConfig(self_collision=False, com_constraint=False))
    arm = full.arm
    ready = prof.posture("ready", arm.joints)
    q0 = np.array([ready.get(j, 0.0) for j in full.joint_names])
    full.set_state(q0)
    targets = _targets(full, rng, n)
    bar.update(1)
    t_full = _solve_times(full, q0, targets, rng)
    bar.update(1)
    t_bare = _solve_times(bare, q0, targets, rng)
    bar.update(1)
    # the same bare step through qpsolvers/OSQP
    r = bare.robot
    cols = [r.get_joint_v_offset(j) for j in bare.joint_names]
    cfgw = bare.config
    w = np.array([cfgw.position_weight] * 3 + [cfgw.orientation_weight] * 3)
    t_osqp = []
    for T in targets:
        q = q0 + rng.uniform(-0.05, 0.05, len(q0))
        bare.set_state(q)
        t0 = time.perf_counter()
        J = r.frame_jacobian(arm.tip_frame, "local_world_aligned")[:, cols]
        Tc = r.get_T_world_frame(arm.tip_frame)
        e = np.concatenate([T[:3, 3] - Tc[:3, 3], so3_log(T[:3, :3] @ Tc[:3, :3].T)])
        s = min(1.0, cfgw.max_linear_speed * bare.dt / max(np.linalg.norm(e[:3]), 1e-12))
        lo = np.maximum(-bare.vmax[:len(q)] * bare.dt, bare.lower[:len(q)] - q)
        hi = np.minimum(bare.vmax[:len(q)] * bare.dt, bare.upper[:len(q)] - q)
        x = solve_osqp(*arm_step_qp(J, s * e, w, lo, hi))
        t_osqp.append(time.perf_counter() - t0)
        if x is None:
            raise RomeoError("OSQP found no solution for the benchmark step")
    bar.update(1)
    tick = _tick_times(args, prof)
    bar.update(1)
    bar.close()
    ms = lambda xs, q: 1000 * float(np.percentile(xs, q))  # noqa: E731
    out = {
        "solves": n,
        "qp_solve_ms_median": ms(t_full, 50), "qp_solve_ms_p99": ms(t_full, 99),
        "qp_solve_ms_bare_placo_median": ms(t_bare, 50),
        "qp_solve_ms_bare_osqp_median": ms(t_osqp, 50),
        "osqp_over_placo_ratio": float(np.median(t_osqp) / np.median(t_bare)),
        "tick_ms_median": tick["median"], "tick_ms_p99": tick["p99"],
        "self_collision_pairs": len(full.collision_pairs),
        "note": "qp_solve_ms_*: arm + trunk step with joint, velocity, self-collision and CoM constraints "
                "(PlaCo); bare = joint and velocity limits only, on PlaCo and on qpsolvers/OSQP (the OSQP time "
                "includes building the QP from PlaCo's Jacobian); tick = read joints, seat the model, solve, "
                "send velocities on the PyBullet backend, physics excluded",
    }
    print(f"QP (arm+trunk, all constraints, PlaCo): median {out['qp_solve_ms_median']:.3f} ms, "
          f"p99 {out['qp_solve_ms_p99']:.3f} ms   [target <= 0.2 ms median]")
    print(f"same step, limits only: PlaCo {out['qp_solve_ms_bare_placo_median']:.3f} ms, qpsolvers/OSQP "
          f"{out['qp_solve_ms_bare_osqp_median']:.3f} ms  (OSQP/PlaCo = {out['osqp_over_placo_ratio']:.1f}x)")
    print(f"control tick on pybullet (read, solve, send): median {out['tick_ms_median']:.3f} ms, "
          f"p99 {out['tick_ms_p99']:.3f} ms   [target <= 1 ms]")
    if args.json:
        write_figures(args.json, out)
    return 0


def _tick_times(args, prof) -> dict[str, float]:
    from romeo_sdk.control.motion import ArmLoop
    from romeo_sdk.control.posture import drive_to
    from romeo_sdk.registry import open_robot
    from romeo_sdk.world.door_spec import DoorSpec

    spec = DoorSpec.random(args.seed)
    spec.robot.forward = 1.2  # nothing in reach: the benchmark moves the arm freely
    times = []
    with open_robot(args.backend, world=spec, seed=args.seed) as robot:
        arm = robot.right_arm
        drive_to(arm, robot.clock, prof.posture("ready", arm.joint_names), timeout=2.5)
        loop = ArmLoop(robot)
        T0 = loop.sync()
        for i in range(args.ticks):
            goal = T0.copy()
            goal[:3, 3] += 0.05 * np.array([np.sin(i / 50), np.cos(i / 70) - 1, 0.5 * np.sin(i / 30)])
            t0 = time.perf_counter()
            loop.sync()
            res = loop.wbc.step_pose(goal)
            arm.command_velocities(res.velocities)
            times.append(time.perf_counter() - t0)
            robot.clock.sleep(loop.dt)
        arm.stop()
    return {"median": 1000 * float(np.median(times)), "p99": 1000 * float(np.percentile(times, 99))}
