"""``romeo eval perception``: handle localization against simulator ground truth.

Each view is a fresh random door (``DoorSpec.random``, procedural levers and
the mesh handles) seen by the robot's camera model (same optics, same noise)
from a sampled pose: 0.4-1.5 m from the handle, up to 40 deg off the door
normal, with random aim, roll and lighting. Some views put the robot's hand
near or on the handle (posed by IK, the camera being the robot's head, aimed
by IK); some show no handle at all (a bare door, or a handle door looked at
away from the handle). Every method sees the same frames.

Each view is a short sequence, as in use: a first detection with no prior,
then tracked frames (independent sensor noise, one render). Hand views start
with two frames before the hand comes in, so the tracker has a prior, which
is how the localizer meets a hand in the door app. The last estimate of a
sequence is the one judged; the first detection is judged too.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from romeo_sdk.errors import RomeoError
from romeo_sdk.evaluation.handle_error import ground_truth_error
from romeo_sdk.evaluation.sim_backend import simulator_uri
from romeo_sdk.figures import write_figures
from romeo_sdk.geometry import inv_T, make_T, rot_z
from romeo_sdk.perception import make_localizer
from romeo_sdk.world.door_spec import DoorSpec, RobotPlacement

DETECT_MM = 20.0  # an ok estimate within this of the truth counts as a detection


@dataclass
class View:
    index: int
    seed: int
    kind: str  # as sampled; the judged kind comes from ground-truth visibility
    spec: DoorSpec
    distance: float
    azimuth_deg: float
    elevation_deg: float
    roll_deg: float
    aim_offset: tuple[float, float]  # fraction of the image half-size
    light: dict
    hand_mode: str = ""  # near | on


def sample_view(seed: int, index: int, mesh_dirs: list[Path], only: str | None = None) -> View:
    rng = np.random.default_rng([seed, index])
    vseed = int(rng.integers(0, 2**31 - 1))
    spec = DoorSpec.random(vseed, mesh_handle_dirs=mesh_dirs, mesh_share=0.3)
    r = rng.random()
    kind = only or ("hand" if r < 0.2 else ("no_handle" if r < 0.3 else "plain"))
    while True:
        az, el = rng.uniform(-40, 40), rng.uniform(-15, 35)
        if math.degrees(math.acos(math.cos(math.radians(az)) * math.cos(math.radians(el)))) <= 40:
            break
    light_dir = rng.normal(size=3)
    light_dir[0], light_dir[2] = abs(light_dir[0]) + 0.3, abs(light_dir[2]) + 0.3
    light = {"direction": tuple(float(v) for v in light_dir), "ambient": float(rng.uniform(0.3, 0.8)),
             "diffuse": float(rng.uniform(0.2, 0.6)), "specular": float(rng.uniform(0.0, 0.2))}
    view = View(index, vseed, kind, spec, float(rng.uniform(0.4, 1.5)), float(az), float(el),
                float(rng.uniform(-8, 8)), (float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5))),
                light, hand_mode="on" if rng.random() < 0.5 else "near")
    if kind == "no_handle" and rng.random() < 0.5:
        spec.handle.kind = "none"  # a bare door
    if kind != "hand":
        # the robot stands well aside, on the far side from the camera, out of view
        side = 1.0 if az > 0 else -1.0
        spec.robot = RobotPlacement(forward=1.5, lateral=-0.19 + 3.2 * side, yaw=0.0)
    return view


def look_at(eye: np.ndarray, target: np.ndarray, roll: float) -> np.ndarray:
    """Optical frame (x right, y down, z forward) at ``eye`` looking at ``target``, z_world up."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_T(np.column_stack([x, y, z]) @ rot_z(roll), eye)


def _in_image(k, T_cam_world: np.ndarray, pts_world: np.ndarray, margin: float = 10) -> np.ndarray:
    p = (T_cam_world[:3, :3] @ pts_world.T).T + T_cam_world[:3, 3]
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = k.fx * p[:, 0] / z + k.cx
        v = k.fy * p[:, 1] / z + k.cy
    return (z > k.min_range) & (z < k.max_range - 0.1) & (u > margin) & (u < k.width - margin) & \
        (v > margin) & (v < k.height - margin)


def _handle_points(T_world_handle: np.ndarray, spec: DoorSpec) -> np.ndarray:
    """Axis point, free end and grip (at stand-off) of the true handle, world frame."""
    h = spec.handle
    L = h.lever_length if h.kind == "lever" else 0.08
    so = h.standoff if h.kind == "lever" else 0.04
    local = np.array([[0, 0, 0], [L, 0, so], [0, 0, so], [L / 2, 0, so]], float)
    return (T_world_handle[:3, :3] @ local.T).T + T_world_handle[:3, 3]


def render_view(view: View, noise: bool, frames: int, backend: str = "pybullet"):
    """Frames of one view on simulator URI ``backend``, how many lead in before the judged part, and the truth."""
    from romeo_sdk.registry import open_robot, with_query

    uri = backend if noise else with_query(backend, noise="0")
    with open_robot(uri, world=view.spec, seed=view.seed) as robot:
        gt = robot.ground_truth
        if gt is None:
            raise RomeoError("the perception evaluation needs a simulator backend with ground truth")
        cam = robot.camera
        cam.set_resolution("vga")
        k = cam.intrinsics
        T_world_base = gt.T_world_base()
        T_world_handle = T_world_base @ gt.T_base_handle()
        hp = _handle_points(T_world_handle, view.spec)
        info: dict = {}
        lead = 0
        if view.kind == "hand":
            T_base_cam, lead, info = _hand_scene(robot, gt, T_world_base, hp, view)
            seq = gt.render_camera(T_base_cam, "vga", lead, view.light)
            _pose_hand(robot, gt, info)
            seq += gt.render_camera(T_base_cam, "vga", frames - 1, view.light)
        else:
            a = math.radians(view.azimuth_deg)
            e = math.radians(view.elevation_deg)
            target = hp[3] if view.kind == "plain" else _away_point(view)
            eye = target + view.distance * np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a),
                                                     math.sin(e)])
            eye[2] = float(np.clip(eye[2], 0.35, 2.1))
            half = np.tan(np.radians(np.array(k.fov_deg) / 2)) * view.distance
            T_world_cam = None
            for shrink in (1.0, 0.6, 0.3, 0.0):
                T0 = look_at(eye, target, math.radians(view.roll_deg))
                aim = target + shrink * (view.aim_offset[0] * half[0] * T0[:3, 0] +
                                         view.aim_offset[1] * half[1] * T0[:3, 1])
                T_world_cam = look_at(eye, aim, math.radians(view.roll_deg))
                if view.kind != "plain" or _in_image(k, inv_T(T_world_cam), hp).all():
                    break
            T_base_cam = inv_T(T_world_base) @ T_world_cam
            seq = gt.render_camera(T_base_cam, "vga", frames, view.light)
        T_cam_world = inv_T(T_world_base @ T_base_cam)
        vis = _in_image(k, T_cam_world, hp, margin=4)
        if view.spec.handle.kind == "none" or not vis.any():
            judged = "no_handle"
        elif vis.all():
            judged = view.kind if view.kind == "hand" and info.get("hand_distance", 1.0) < 0.12 else "plain"
        else:
            judged = "partial"  # a handle cut by the image border: neither kind, not judged
        T_cam_handle = T_cam_world @ T_world_handle
        info.update(judged=judged, distance_m=float(np.linalg.norm(T_cam_handle[:3, 3])),
                    view_angle_deg=float(np.degrees(np.arccos(min(1.0, abs(
                        T_cam_handle[:3, 2] @ (T_cam_handle[:3, 3] / np.linalg.norm(T_cam_handle[:3, 3]))))))))
        return seq, lead, T_cam_handle, info


def _away_point(view: View) -> np.ndarray:
    """A point of the door panel well away from the handle (toward the hinge, lower)."""
    s = view.spec
    y = s.hinge_sign * s.width * 0.3
    return np.array([0.0, y, max(0.5, s.handle.height - 0.35)])


def _hand_scene(robot, gt, T_world_base, hp, view: View):
    """IK for the hand (arm and trunk), then the head aimed at the grip; the lead-in frames
    show the arm at rest, the trunk and head already where they will be."""
    from romeo_sdk.control.ik import KinematicIK
    from romeo_sdk.parts.camera import T_frame_optical

    prof = robot.profile
    # the hand the door app would use: the arm on the side the robot stands for
    arm = prof.arm_on(view.spec.robot.shoulder)
    head = next(iter(prof.heads.values()))
    camspec = next(iter(prof.cameras.values()))
    g = prof.grippers[prof.hand_of(arm.name)]
    T_base_world = inv_T(T_world_base)
    grip_b = T_base_world[:3, :3] @ hp[3] + T_base_world[:3, 3]
    axis_b = T_base_world[:3, :3] @ hp[2] + T_base_world[:3, 3]
    # hand target: the grip through the grasp region ("on"), or 3-8 cm in front of it ("near"),
    # palm toward the door, fingers' closing axis along the lever
    zt = grip_b - axis_b
    zt /= np.linalg.norm(zt)
    yt = np.array([1.0, 0.0, 0.0])  # the robot faces the door along its base +x
    yt -= zt * (yt @ zt)
    yt /= np.linalg.norm(yt)
    R = np.column_stack([np.cross(yt, zt), yt, zt])
    rng = np.random.default_rng(view.seed)
    if view.hand_mode == "on":
        p_tip = grip_b - R @ np.asarray(g.grasp_region_center)
    else:
        p_tip = grip_b + np.array([-1.0, 0.0, 0.0]) * rng.uniform(0.03, 0.08) + rng.uniform(-0.02, 0.02, 3)
    joints = (*arm.joints, *arm.whole_body_joints)
    best = None
    for start in ("ready", "rest"):
        for w in (0.3, 0.05, 0.0):
            ik = KinematicIK(robot.model)
            ik.set(prof.postures.get(start, {}))
            err = ik.reach(arm.tip_frame, joints, make_T(R, p_tip), rot_weight=w)
            if best is None or err < best[0] - 1e-4:
                best = (err, ik)
        if best[0] < 0.01:
            break
    err, ik = best
    q_arm = ik.positions(joints)
    ik.aim(camspec.frame, T_frame_optical(camspec), head.aim_joints, grip_b)
    head_q = ik.positions(head.joints)
    rest = {j: prof.postures["rest"][j] for j in arm.joints if j in prof.postures["rest"]}
    trunk = {j: q_arm[j] for j in arm.whole_body_joints}
    gt.set_joint_positions({**head_q, **trunk, **rest})
    T_base_cam = ik.T_base(camspec.frame) @ T_frame_optical(camspec)
    return T_base_cam, 2, {"hand_q": {**q_arm, g.joint: 0.6 if view.hand_mode == "near" else 0.2},
                           "ik_error_m": err, "tip_frame": arm.tip_frame, "arm": arm.name, "grip_b": grip_b}


def _pose_hand(robot, gt, info: dict) -> None:
    gt.set_joint_positions(info["hand_q"])
    T_hand = gt.T_base_hand(info["arm"])
    info["hand_distance"] = float(np.linalg.norm(T_hand[:3, 3] - info["grip_b"]))
    del info["grip_b"]


# ------------------------------------------------------------------ running
_LOCALIZERS: dict[tuple[str, ...], dict] = {}


def _localizers(methods: tuple[str, ...], frame) -> dict:
    """This process's localizers, made and warmed on its first view (first calls pay for imports and
    caches, not the method); each is reset before every view."""
    if methods not in _LOCALIZERS:
        locs = {m: make_localizer(m) for m in methods}
        for loc in locs.values():
            loc.localize(frame)
        _LOCALIZERS[methods] = locs
    return _LOCALIZERS[methods]


def view_row(job: tuple) -> dict:
    """One view rendered and given to every method: ``job`` is (view, methods, noise, frames, backend)."""
    view, methods, noise, frames, backend = job
    seq, lead, T_true, info = render_view(view, noise, frames, backend)
    locs = _localizers(tuple(methods), seq[0])
    row = {"index": view.index, "seed": view.seed, "kind": info["judged"], "sampled_kind": view.kind,
           "handle": view.spec.handle.kind, "hinge_side": view.spec.hinge_side,
           "standoff_m": view.spec.handle.standoff, "distance_m": info["distance_m"],
           "view_angle_deg": info["view_angle_deg"], "hand_mode": view.hand_mode if view.kind == "hand" else "",
           "hand_distance_m": info.get("hand_distance"), "door": view.spec.to_dict(), "methods": {}}
    for name, loc in locs.items():
        if name == "seed":
            # the 2017 flag was set per door in its launch file, and an operator clicked
            # on the handle to start the blob tracker: both emulated from the scene
            loc.config.handle_on_right = view.spec.hinge_side == "left"
            loc.reset(click=_click(seq[0].intrinsics, T_true) if row["kind"] in ("plain", "hand") else None)
        else:
            loc.reset()
        ests = [loc.localize(f) for f in seq]
        first, last = ests[0 if lead == 0 else lead], ests[-1]
        res = {"status": last.status.value, "track": last.track.value, "reason": last.reason,
               "first_status": first.status.value, "confidence": last.confidence,
               "first_ms": 1000 * ests[0].elapsed_s,
               "track_ms": [1000 * e.elapsed_s for e in ests[1:]],
               "T_camera_handle": last.T_camera_handle.tolist() if last.ok else None}
        if last.ok:
            res.update(ground_truth_error(last, T_true))
        if first.ok and lead == 0:
            res["first_position_mm"] = ground_truth_error(first, T_true)["position_mm"]
        row["methods"][name] = res
    row["T_camera_handle_true"] = T_true.tolist()
    row["_frame"] = seq[-1]
    return row


def run_views(views: list[View], methods: list[str], noise: bool, frames: int, progress=None,
              workers: int = 1, executor: str = "local", address: str | None = None,
              backend: str = "pybullet") -> list[dict]:
    """Every view's row, in view order, whichever executor ran them (views are seeded: the same rows)."""
    from romeo_sdk.evaluation.executor import run_jobs

    out = []
    jobs = [(v, list(methods), noise, frames, backend) for v in views]
    for row in run_jobs(view_row, jobs, workers, executor, address):
        out.append(row)
        if progress is not None:
            progress(row)
    return sorted(out, key=lambda r: r["index"])


def _click(k, T_cam_handle: np.ndarray, along: float = 0.04) -> tuple[float, float]:
    """Where an operator would click: the grip, ``along`` m along the lever from the axis."""
    p = T_cam_handle[:3, :3] @ np.array([along, 0.0, 0.05]) + T_cam_handle[:3, 3]
    return (float(k.fx * p[0] / p[2] + k.cx), float(k.fy * p[1] / p[2] + k.cy))


def _median(x) -> float | None:
    return float(np.median(x)) if len(x) else None


def _pct(x, q) -> float | None:
    return float(np.percentile(x, q)) if len(x) else None


def summarize(rows: list[dict], method: str) -> dict:
    handle = [r for r in rows if r["kind"] in ("plain", "hand")]
    none = [r for r in rows if r["kind"] == "no_handle"]
    hand = [r for r in rows if r["kind"] == "hand"]
    m = [r["methods"][method] for r in handle]
    ok = [x for x in m if x["status"] == "ok"]
    det = [x for x in ok if x["position_mm"] <= DETECT_MM]
    first = [r["methods"][method] for r in handle if r["sampled_kind"] != "hand"]
    track_ms = [t for r in rows for t in r["methods"][method]["track_ms"]]
    first_ms = [r["methods"][method]["first_ms"] for r in rows]
    hand_ok = [r["methods"][method] for r in hand if r["methods"][method]["status"] == "ok"]
    statuses: dict[str, int] = {}
    for r in rows:
        s = r["methods"][method]["status"]
        statuses[s] = statuses.get(s, 0) + 1
    return {
        "method": method,
        "views": len(rows), "views_with_handle": len(handle), "views_without_handle": len(none),
        "views_with_hand": len(hand), "views_partial": sum(r["kind"] == "partial" for r in rows),
        "detection_rate": len(det) / len(handle) if handle else None,
        "false_positive_rate": (sum(r["methods"][method]["status"] == "ok" for r in none) / len(none))
        if none else None,
        "position_error_mm_median": _median([x["position_mm"] for x in ok]),
        "position_error_mm_p95": _pct([x["position_mm"] for x in ok], 95),
        "axis_error_deg_median": _median([x["axis_deg"] for x in ok]),
        "normal_error_deg_median": _median([x["normal_deg"] for x in ok]),
        "hand_occlusion_error_mm_median": _median([x["position_mm"] for x in hand_ok]),
        "hand_occlusion_detection_rate": (sum(x["position_mm"] <= DETECT_MM for x in hand_ok) / len(hand))
        if hand else None,
        "first_detection_rate": (sum(x.get("first_position_mm", 1e9) <= DETECT_MM for x in first) / len(first))
        if first else None,
        "hz_median": 1000.0 / _median(track_ms) if track_ms else None,
        "tracking_ms_median": _median(track_ms),
        "first_detection_ms_median": _median(first_ms),
        "first_detection_ms_p95": _pct(first_ms, 95),
        "statuses": statuses,
    }


TARGETS = {
    "detection_rate": (">=", 0.98), "false_positive_rate": ("<=", 0.01),
    "position_error_mm_median": ("<=", 5.0), "position_error_mm_p95": ("<=", 15.0),
    "axis_error_deg_median": ("<=", 2.0), "normal_error_deg_median": ("<=", 1.0),
    "hand_occlusion_error_mm_median": ("<=", 10.0), "hz_median": (">=", 150.0),
    "first_detection_ms_median": ("<=", 20.0),
}


def _fmt(v) -> str:
    if v is None:
        return "-"
    return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


def _grip_front_cm(r: dict) -> float:
    """How far the front of the grip stands off the door (what the 2017 slab had to contain)."""
    h = r["door"]["handle"]
    if h["kind"] == "mesh":
        return 5.0  # the DoorGym levers' fronts are at 48-55 mm (README in ../shared/handles)
    return 100 * (h["standoff"] + h["grip_diameter"] / 2)


BUCKETS = [("grip front < 5.5 cm", lambda r: _grip_front_cm(r) < 5.5),
           ("grip front 5.5-9.5 cm", lambda r: 5.5 <= _grip_front_cm(r) <= 9.5),
           ("grip front > 9.5 cm", lambda r: _grip_front_cm(r) > 9.5),
           ("procedural lever", lambda r: r["handle"] == "lever"),
           ("mesh handle", lambda r: r["handle"] == "mesh"),
           ("distance < 0.8 m", lambda r: r["distance_m"] < 0.8),
           ("distance >= 0.8 m", lambda r: r["distance_m"] >= 0.8),
           ("view angle > 25 deg", lambda r: r["view_angle_deg"] > 25)]


def breakdown(rows: list[dict], method: str) -> dict[str, dict]:
    """Detection rate per kind of view: where a method fails, by door parameter."""
    out = {}
    judged = [r for r in rows if r["kind"] in ("plain", "hand")]
    for name, pred in BUCKETS:
        sel = [r for r in judged if pred(r)]
        hits = sum(r["methods"][method]["status"] == "ok" and
                   r["methods"][method]["position_mm"] <= DETECT_MM for r in sel)
        out[name] = {"views": len(sel), "detection_rate": hits / len(sel) if sel else None}
    return out


def table(summaries: dict[str, dict]) -> str:
    keys = ["detection_rate", "false_positive_rate", "position_error_mm_median", "position_error_mm_p95",
            "axis_error_deg_median", "normal_error_deg_median", "hand_occlusion_error_mm_median",
            "hand_occlusion_detection_rate", "first_detection_rate", "hz_median", "first_detection_ms_median",
            "first_detection_ms_p95"]
    names = list(summaries)
    lines = [f"{'figure':34s}" + "".join(f"{n:>12s}" for n in names) + f"{'target':>12s}"]
    for key in keys:
        tgt = TARGETS.get(key)
        cells = ""
        for n in names:
            v = summaries[n][key]
            mark = ""
            if tgt is not None and v is not None:
                good = v >= tgt[1] if tgt[0] == ">=" else v <= tgt[1]
                mark = " " if good else "!"
            cells += f"{_fmt(v) + mark:>12s}"
        lines.append(f"{key:34s}{cells}{(tgt[0] + ' ' + _fmt(tgt[1])) if tgt else '':>12s}")
    s0 = next(iter(summaries.values()))
    lines.append("detection rate by view:")
    for b in s0["by_view"]:
        cells = "".join(f"{_fmt(summaries[n]['by_view'][b]['detection_rate']):>12s}" for n in names)
        lines.append(f"  {b:32s}{cells}{'n=' + str(s0['by_view'][b]['views']):>12s}")
    lines.append(f"views: {s0['views']} ({s0['views_with_handle']} with a handle, {s0['views_with_hand']} of them "
                 f"with the hand, {s0['views_without_handle']} without, {s0['views_partial']} cut by the border)")
    for n, s in summaries.items():
        lines.append(f"{n} statuses: {s['statuses']}")
    lines.append("! = misses its target")
    return "\n".join(lines)


def run_perception_eval(args) -> int:
    from tqdm import tqdm

    from romeo_sdk.world.handles import default_handle_dirs, handle_dirs

    if args.views < 1:
        raise RomeoError("--views must be at least 1")
    backend = getattr(args, "backend", None)
    if backend and "noise=" in backend:
        raise RomeoError(f"--backend {backend!r}: the depth noise is --noise, not a backend option")
    backend = simulator_uri(backend, "the perception evaluation judges views")
    methods = ["ours", "seed"] if args.method == "both" else [args.method]
    mesh_dirs = handle_dirs(args.handles) if args.handles else default_handle_dirs()
    views = [sample_view(args.seed, i, mesh_dirs, args.only) for i in range(args.views)]
    with tqdm(total=len(views), desc="perception views", unit="view", file=sys.stderr) as bar:
        rows = run_views(views, methods, args.noise == "sr300", args.frames, progress=lambda r: bar.update(1),
                         workers=getattr(args, "workers", 1), executor=getattr(args, "executor", "local"),
                         address=getattr(args, "address", None), backend=backend)
    summaries = {m: {**summarize(rows, m), "by_view": breakdown(rows, m)} for m in methods}
    print(table(summaries))
    out = Path(args.json)
    primary = dict(summaries[methods[0]])
    if "seed" in summaries and "ours" in summaries:  # the same frames: ratios are fair
        o, b = summaries["ours"], summaries["seed"]
        primary["hz_ratio_vs_seed"] = o["hz_median"] / b["hz_median"] if o["hz_median"] and b["hz_median"] else None
        primary["position_error_ratio_vs_seed"] = (o["position_error_mm_median"] / b["position_error_mm_median"]
                                                   if b["position_error_mm_median"] else None)
        print(f"ours vs seed on the same frames: {primary['hz_ratio_vs_seed']:.1f}x the rate, "
              f"{primary['position_error_ratio_vs_seed']:.2f}x the median position error")
    doc = {**primary, "seed": args.seed, "noise": args.noise, "backend": backend, "frames_per_view": args.frames,
           "mesh_handles": [str(d) for d in mesh_dirs],
           "methods": summaries, "per_view": [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]}
    write_figures(out, doc)
    png = Path(args.png) if args.png else out.with_suffix(".png")
    from romeo_sdk.evaluation.perception_report import write_report

    write_report(rows, methods, summaries, png)
    print(f"wrote {png}")
    return 0
