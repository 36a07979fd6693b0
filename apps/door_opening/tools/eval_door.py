"""``romeo eval door``: the door app on N seeded random doors, judged from simulator ground truth.

The app never sees ground truth; this evaluator does, and only to judge. An
opening succeeds when, after the app's retract (or wherever it stopped):
the hinge is at >= 0.35 rad, the handle is not held, the arm is back at rest
(every joint within 0.05 rad), no joint went past its URDF limit and no
self-collision pair of the profile touched at any tick. A close succeeds when
the hinge ends below 0.05 rad with the latch engaged. Each failing door's
spec is written out, so ``romeo door --door FILE`` replays it.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from romeo_sdk.errors import DoorSpecError, RomeoError
from romeo_sdk.evaluation.sim_backend import simulator_uri
from romeo_sdk.figures import plain, write_figures

OPEN_HINGE = 0.35
CLOSED_HINGE = 0.05
REST_TOLERANCE = 0.05
LIMIT_TOLERANCE = 0.005  # rad past the URDF limit (PyBullet's limits are soft) that counts as a violation
# control ticks between two self-collision checks; a check costs a simulator ~50 ms, which on a world
# served in real time (a NAOqi stub) is 50 ms its physics does not step, so there it is rarer
COLLISION_EVERY, COLLISION_EVERY_SERVED = 10, 100


def door_drawn(seed: int, index: int, mesh_dirs: list[str]):
    """Door ``index`` of the eval with ``seed`` as ``DoorSpec.random`` draws it."""
    from romeo_sdk.world.door_spec import DoorSpec

    rng = np.random.default_rng([seed, index, 5])
    return DoorSpec.random(int(rng.integers(0, 2**31 - 1)), mesh_handle_dirs=mesh_dirs or None)


def door_for(seed: int, index: int, mesh_dirs: list[str]):
    """Door ``index`` of the eval with ``seed``, the robot standing clear of its swing (``stand_clear``)."""
    from .stance import stand_clear

    return stand_clear(door_drawn(seed, index, mesh_dirs))


class _Monitor:
    """Every control tick: joint limits of every arm (the app may use either); every ``every``-th:
    self-collision pairs (ground truth, evaluator only)."""

    def __init__(self, robot, gt, every: int = COLLISION_EVERY) -> None:
        self.robot, self.gt, self.every = robot, gt, every
        self.names = list(dict.fromkeys(n for arm in robot.arms.values() for n in arm.joint_names))
        j = robot.model.joints
        self.lower = np.array([j[n].lower for n in self.names])
        self.upper = np.array([j[n].upper for n in self.names])
        self.violations: list[str] = []
        self.collisions: list[str] = []
        self.ticks = 0

    def __call__(self, now: float) -> None:
        self.ticks += 1
        q = self.robot.hardware.read_joints(self.names).position
        bad = (q < self.lower - LIMIT_TOLERANCE) | (q > self.upper + LIMIT_TOLERANCE)
        if bad.any() and len(self.violations) < 20:
            self.violations += [f"{n} {q[i]:+.3f} at t={now:.2f}" for i, n in enumerate(self.names) if bad[i]]
        if self.ticks % self.every == 0 and len(self.collisions) < 20:
            self.collisions += [f"{a}-{b} at t={now:.2f}" for a, b in self.gt.self_collisions()]


def _judge_open(robot, monitor: _Monitor) -> dict:
    gt = monitor.gt
    rest = robot.profile.postures.get("rest", {})
    rest_err = 0.0
    for arm in robot.arms.values():  # every arm: the app may use either
        q = arm.state().position
        rest_err = max(rest_err, *(abs(q[i] - rest.get(n, 0.0)) for i, n in enumerate(arm.joint_names)))
    checks = {"hinge_rad": gt.hinge_angle(), "released": not gt.grasped(), "rest_error_rad": float(rest_err),
              "limit_violations": list(monitor.violations), "self_collisions": list(monitor.collisions)}
    checks["success"] = bool(checks["hinge_rad"] >= OPEN_HINGE and checks["released"]
                             and rest_err <= REST_TOLERANCE and not monitor.violations
                             and not monitor.collisions)
    return checks


def _click(robot, gt) -> tuple[float, float]:
    """The 2017 operator's click on the grip (the evaluator plays the user of the seed recipe)."""
    from romeo_sdk.evaluation.perception_eval import _click as click_at
    from romeo_sdk.geometry import inv_T

    cam = next(iter(robot.cameras.values()))
    T = inv_T(cam.T_base_camera()) @ gt.T_base_handle()
    return click_at(cam.intrinsics, T, along=0.06)


def run_episode(seed: int, index: int, mode: str = "ours", close: bool = False,
                mesh_dirs: tuple[str, ...] = (), overrides: dict | None = None, backend: str = "pybullet") -> dict:
    from romeo_sdk.evaluation.sim_backend import simulated
    from romeo_sdk.registry import open_robot

    try:
        spec = door_for(seed, index, list(mesh_dirs))
    except DoorSpecError as e:  # no stance clear of this door's swing: a failed setup, not a lost batch
        return _setup_failed(seed, index, mode, close, mesh_dirs, e)
    row: dict = {"index": index, "door_seed": spec.seed, "mode": mode, "door": spec.to_dict()}
    # on a backend that serves the door (a NAOqi stub), the judge reads the server's world
    with simulated(backend, spec, int(spec.seed or 0)) as sim, \
            open_robot(sim.uri, world=spec, seed=int(spec.seed or 0)) as robot:
        gt = sim.ground_truth or robot.ground_truth
        monitor = _Monitor(robot, gt, COLLISION_EVERY if sim.ground_truth is None else COLLISION_EVERY_SERVED)
        robot.clock.on_tick.append(monitor)
        judged: dict = {}

        def on_phase(name: str, event: str, detail: str) -> None:
            if name == "retract" and event in ("ok", "failed"):
                judged.update(_judge_open(robot, monitor))

        app = _app(robot, mode, on_phase, overrides or {}, gt)
        try:
            res = app.run(close=close)
        except RomeoError as e:  # never lose a batch to one door
            from ..episode import EpisodeResult

            res = EpisodeResult(False, None, failure_reason=f"{type(e).__name__}: {e}", failed_phase="?")
        if not judged:
            judged.update(_judge_open(robot, monitor))
        row.update(app_success=res.success, app_door_angle=res.door_angle_rad, failure_reason=res.failure_reason,
                   failed_phase=res.failed_phase, sim_time_s=res.sim_time_s, wall_time_s=res.wall_time_s,
                   phases=[vars(p) for p in res.phases], **judged)
        if close:
            row["close_success"] = bool(judged["success"] and gt.hinge_angle() < CLOSED_HINGE and gt.latched())
            row["final_hinge_rad"] = gt.hinge_angle()
    if not row["success"] and not row["failed_phase"]:
        row["failed_phase"], row["failure_reason"] = "judged", _judged_why(row)
    return row


def _app(robot, mode: str, on_phase, overrides: dict, gt):
    """The door app (``overrides`` set on the robot's configuration), or the 2017 recipe with the
    evaluator clicking on the handle as its operator did (its numbers are 2017's: no overrides)."""
    from ..app import DoorOpeningApp
    from ..config import DoorAppConfig
    from ..seed_recipe import LOOK_2017, SeedRecipe

    if mode != "seed":
        config = DoorAppConfig.for_robot(robot.profile.name).with_overrides(overrides, where="--set")
        return DoorOpeningApp(robot, config=config, on_phase=on_phase)
    # the 2017 demo looked with its own head pose before the click
    app = SeedRecipe(robot, on_phase=on_phase)
    head = next(iter(robot.heads.values()))
    head.set_targets({k: v for k, v in LOOK_2017.items() if k in head.joint_names})
    robot.clock.sleep(1.5)
    app.click = _click(robot, gt)
    return app


def _judged_why(row: dict) -> str:
    """What went wrong, as ground truth sees it, where the app itself did not say."""
    why = []
    if row["hinge_rad"] < OPEN_HINGE:
        why.append(f"hinge {row['hinge_rad']:.2f} rad < {OPEN_HINGE}")
    if not row["released"]:
        why.append("handle still held")
    if row["rest_error_rad"] > REST_TOLERANCE:
        why.append(f"arm {row['rest_error_rad']:.2f} rad from rest")
    if row["limit_violations"]:
        why.append(f"limit: {row['limit_violations'][0]}")
    if row["self_collisions"]:
        why.append(f"self-collision: {row['self_collisions'][0]}")
    return "; ".join(why)


def _setup_failed(seed: int, index: int, mode: str, close: bool, mesh_dirs: tuple[str, ...], e: Exception) -> dict:
    """The row of a door no episode could be set up for: it counts as a failure, and takes no time."""
    spec = door_drawn(seed, index, list(mesh_dirs))
    row = {"index": index, "door_seed": spec.seed, "mode": mode, "door": spec.to_dict(), "success": False,
           "app_success": False, "app_door_angle": None, "failed_phase": "setup", "failure_reason": str(e),
           "sim_time_s": None, "wall_time_s": None, "phases": [], "hinge_rad": 0.0, "released": True,
           "rest_error_rad": 0.0, "limit_violations": [], "self_collisions": []}
    if close:
        row.update(close_success=False, final_hinge_rad=0.0)
    return row


def _episode(job):
    return run_episode(*job)


def _journal_header(args, mesh_dirs: tuple[str, ...], overrides: dict, backend: str) -> dict:
    """What makes two evaluations the same one (a resume refuses another's journal)."""
    header = {"seed": args.seed, "close": args.close, "mesh_handles": list(mesh_dirs)}
    if overrides:  # (a journal without them is the defaults' evaluation)
        header["overrides"] = overrides
    if backend != "pybullet":  # (likewise the default simulator's)
        header["backend"] = backend
    return header


def _overrides(args) -> dict:
    """``--set NAME=VALUE`` for every episode of the app, checked before any episode runs: a typo
    refused at once, not after an hour of doors run on the defaults."""
    from romeo_sdk.cli.replay import parse_overrides

    from ..config import DoorAppConfig

    overrides = parse_overrides(getattr(args, "set", None) or [])
    DoorAppConfig.for_robot("romeo").with_overrides(overrides, where="--set")
    return overrides


def run(args) -> int:
    from tqdm import tqdm

    from romeo_sdk.world.handles import default_handle_dirs, handle_dirs

    for name in ("doors", "workers"):
        if getattr(args, name) < 1:
            raise RomeoError(f"--{name} must be at least 1")
    mesh_dirs = tuple(str(d) for d in (handle_dirs(args.handles) if args.handles else default_handle_dirs()))
    overrides = _overrides(args)
    modes = ["ours", "seed"] if args.mode == "both" else [args.mode]
    backend = simulator_uri(getattr(args, "backend", None), "the door evaluation judges doors", served=True)
    jobs = [(args.seed, i, m, args.close, mesh_dirs, overrides, backend)
            for m in modes for i in range(args.doors)]
    journal = Journal(Path(args.json), _journal_header(args, mesh_dirs, overrides, backend))
    done = journal.resume(jobs) if getattr(args, "resume", False) else journal.start()
    rows: list[dict] = list(done.values())
    todo = [j for j in jobs if (j[2], j[1]) not in done]
    with tqdm(total=len(jobs), initial=len(rows), desc="door episodes", unit="door", file=sys.stderr) as bar:
        for r in _episodes(todo, args.workers, executor=getattr(args, "executor", "local"),
                           address=getattr(args, "address", None)):
            journal.add(r)
            rows.append(r)
            bar.set_postfix(ok=sum(x["success"] for x in rows))
            bar.update(1)
    rows.sort(key=lambda r: (r["mode"], r["index"]))
    out: dict = {"doors": args.doors, "seed": args.seed, "close": args.close, "mesh_handles": list(mesh_dirs),
                 "overrides": overrides, "backend": backend}
    for m in modes:
        sel = [r for r in rows if r["mode"] == m]
        fig = _figures(sel, args.close)
        out[m] = fig
    main = out[modes[0]]
    out.update({k: main[k] for k in ("success_rate", "close_success_rate", "episode_sim_time_s_median",
                                     "episode_wall_s_median", "failures_by_phase")})
    _print_table(out, modes)
    json_path = Path(args.json)
    fail_dir = json_path.with_suffix("").parent / (json_path.stem + "_failures")
    failing = []
    for r in rows:
        if not r["success"]:
            from romeo_sdk.world.door_spec import DoorSpec

            fail_dir.mkdir(parents=True, exist_ok=True)
            p = fail_dir / f"{r['mode']}_door_{r['index']:03d}.json"
            DoorSpec.from_dict(r["door"]).save(p)
            failing.append({"mode": r["mode"], "index": r["index"], "spec": str(p), "phase": r["failed_phase"],
                            "reason": r["failure_reason"]})
    out["failing_doors"] = failing
    out["episodes"] = rows
    write_figures(json_path, out)
    if failing:
        sets = "".join(f" --set {k}={json.dumps(v)}" for k, v in overrides.items())
        print(f"wrote {len(failing)} failing door specs to {fail_dir} (replay one: romeo door --door FILE{sets})")
    from .eval_report import write_door_report

    png = write_door_report(rows, json_path.with_suffix(".png"))
    print(f"wrote {png}")
    journal.remove()
    return 0


# episodes a worker process runs before a fresh one takes its place
EPISODES_PER_WORKER = 25


def _episodes(jobs: list, workers: int, run=None, executor: str = "local", address: str | None = None):
    """The episodes' rows as they finish: in this process, ``workers`` spawned ones, or on Ray.

    A process that has run many episodes holds on to memory (one measured
    ~12 MB more per door, 1.3 GB after 97): each worker is replaced after
    ``EPISODES_PER_WORKER``, so a long evaluation's memory stays bounded.
    Episodes are seeded and independent, so which process ran one changes
    nothing in its row. ``run``: what each job runs (the episode).
    """
    from romeo_sdk.evaluation.executor import run_jobs

    yield from run_jobs(run or _episode, jobs, workers, executor, address, tasks_per_worker=EPISODES_PER_WORKER)


class Journal:
    """Each finished episode, one JSON line, beside the evaluation's JSON (``NAME.episodes.jsonl``).

    An evaluation killed after an hour keeps its episodes: ``--resume`` runs
    only the doors the journal lacks. Episodes are seeded, so a resumed row is
    the row a re-run would give (wall times aside). The first line says which
    evaluation the journal belongs to; another one's is refused, not mixed in.
    """

    def __init__(self, json_path: Path, header: dict) -> None:
        self.path, self.header = json_path.with_suffix(".episodes.jsonl"), header

    def start(self) -> dict:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(self.header) + "\n")
        return {}

    def resume(self, jobs: list) -> dict:
        """The rows of ``jobs`` that the journal holds, by (mode, index); a fresh journal if there is none."""
        if not self.path.is_file():
            return self.start()
        lines = self.path.read_text().splitlines() or [""]
        try:
            head = json.loads(lines[0])
        except json.JSONDecodeError:
            head = None  # a header a kill cut short: nothing after it can be trusted either
        if head != self.header:
            raise RomeoError(f"{self.path} is the journal of another evaluation ({head}, not {self.header}): "
                             "delete it, or give this one another --json")
        wanted, rows = {(j[2], j[1]) for j in jobs}, {}
        for line in lines[1:]:
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                break  # the line a kill cut short: that episode runs again
            if (r["mode"], r["index"]) in wanted:
                rows[(r["mode"], r["index"])] = r
        self.path.write_text("\n".join([lines[0], *(json.dumps(r) for r in rows.values())]) + "\n")
        print(f"resuming: {len(rows)} of {len(jobs)} episodes from {self.path}", file=sys.stderr)
        return rows

    def add(self, row: dict) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps(row, default=plain) + "\n")

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


def _figures(rows: list[dict], close: bool) -> dict:
    ok = [r for r in rows if r["success"]]
    fails: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            fails[r["failed_phase"] or "?"] = fails.get(r["failed_phase"] or "?", 0) + 1
    fig = {
        "episodes": len(rows),
        "success_rate": len(ok) / len(rows),
        "close_success_rate": (sum(bool(r.get("close_success")) for r in rows) / len(rows)) if close else None,
        # over the episodes that ran: a door refused at setup (see _setup_failed) took no time
        "episode_sim_time_s_median": _median([r["sim_time_s"] for r in rows]),
        "episode_wall_s_median": _median([r["wall_time_s"] for r in rows]),
        "setup_failures": sum(1 for r in rows if r["failed_phase"] == "setup"),
        "app_says_success_but_judged_failed": sum(1 for r in rows if r["app_success"] and not r["success"]),
        "judged_success_but_app_says_failed": sum(1 for r in rows if r["success"] and not r["app_success"]),
        "failures_by_phase": dict(sorted(fails.items(), key=lambda kv: -kv[1])),
        "limit_violation_episodes": sum(1 for r in rows if r["limit_violations"]),
        "self_collision_episodes": sum(1 for r in rows if r["self_collisions"]),
    }
    for side in ("left", "right"):
        s = [r for r in rows if r["door"]["hinge_side"] == side]
        fig[f"success_rate_hinge_{side}"] = (sum(r["success"] for r in s) / len(s)) if s else None
    return fig


def _median(values: list) -> float:
    ran = [v for v in values if v is not None]
    return float(np.median(ran)) if ran else math.nan


def _print_table(out: dict, modes: list[str]) -> None:
    print(f"{'figure':40s}" + "".join(f"{m:>10s}" for m in modes) + f"{'target':>10s}")
    for k, tgt in (("success_rate", ">= 0.95"), ("close_success_rate", ">= 0.90"),
                   ("episode_sim_time_s_median", "<= 40"), ("episode_wall_s_median", "<= 15"),
                   ("success_rate_hinge_left", ""), ("success_rate_hinge_right", "")):
        vals = []
        for m in modes:
            v = out[m].get(k)
            vals.append("-" if v is None else (f"{v:.3f}" if isinstance(v, float) and not math.isnan(v) else str(v)))
        print(f"{k:40s}" + "".join(f"{v:>10s}" for v in vals) + f"{tgt:>10s}")
    for m in modes:
        print(f"{m}: failures by phase {out[m]['failures_by_phase']}")
