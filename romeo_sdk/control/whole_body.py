"""WholeBodyController: one PlaCo QP per tick for an arm chain plus its whole-body joints.

Why one QP: the 2017 pseudo-inverse took every twist at face value, so near a
singularity it asked for huge joint rates. Here the hand task is soft, and the
limits are hard constraints of the same problem: joint limits (with the
profile's margins), velocity limits at the tick's dt, the safety layer's braking
plan where the profile gives one (each step within ``acceleration * dt`` of the
velocity the arm holds, and slow enough to stop at a bound), self-collision distances
(the profile's link pairs, as convex hulls), and the centre of mass inside the
feet's support polygon. Near a singularity the task simply goes unmet.

The controller owns a kinematic copy of the robot. Each tick it is set to the
measured joint positions, the QP is solved, and the step it took is sent as
velocities through the safe arm, so the safety layer still has the last word.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from romeo_sdk.control.safety import velocity_window
from romeo_sdk.errors import RomeoError
from romeo_sdk.geometry import pose_error, so3_exp, so3_log
from romeo_sdk.profiles.profile import RobotProfile
from romeo_sdk.quiet import quiet_stdout

_PLACO_LOCK_ENV = "ROS_PACKAGE_PATH"


class ControlError(RomeoError):
    """The controller could not be built or fed (unknown frame, bad target)."""


@dataclass
class ControllerConfig:
    position_weight: float = 1.0
    orientation_weight: float = 0.3  # per rad against per m: 1 deg ~ 5 mm
    posture_weight: float = 1e-9  # pulls toward a reference posture, only where the hand task leaves room
    posture_rate: float = 0.02  # share of the posture error asked for per tick
    max_linear_speed: float = 0.15  # m/s the hand target may move
    max_angular_speed: float = 0.8  # rad/s
    self_collision: bool = True
    com_constraint: bool = True
    gaze: bool = False  # also move the head to keep gaze_target centred
    regularization: float = 1e-9  # weight on the joint step itself (rad^2), against the tasks' errors
    return_speed: float = 0.2  # rad/s at which a joint found past its bound is brought back


@dataclass
class ControlResult:
    """One tick's answer. ``velocities`` follow ``joint_names``; all zero when not ok."""

    ok: bool
    joint_names: tuple[str, ...]
    velocities: np.ndarray
    head_targets: dict[str, float] = field(default_factory=dict)
    position_error: float = 0.0  # m, hand to its goal after this step (model)
    orientation_error: float = 0.0  # rad
    reason: str = ""
    solve_s: float = 0.0
    _limiting: list[str] | Callable[[], list[str]] = field(default_factory=list, repr=False)

    @property
    def limiting(self) -> list[str]:
        """Constraints at their bound this tick.

        Found when first asked for: the self-collision distances and the CoM check cost as
        much as the solve itself, and most ticks' answers are never asked why they fell short.
        """
        if callable(self._limiting):
            self._limiting = self._limiting()
        return self._limiting


class WholeBodyController:
    """``step_pose`` / ``step_twist`` once per tick; ``q`` must be the measured joint positions."""

    def __init__(self, profile: RobotProfile, model, arm: str | None = None,
                 config: ControllerConfig | None = None, dt: float | None = None) -> None:
        import placo

        self.profile = profile
        self.config = config or ControllerConfig()
        self.arm = profile.arms[arm or next(iter(profile.arms))]
        self.dt = dt or profile.control.tick
        os.environ.setdefault(_PLACO_LOCK_ENV, str(model.package_dir))  # placo finds package:// meshes here
        with quiet_stdout(stderr=True):  # placo lists the link pairs touching in the neutral pose
            self.robot = placo.RobotWrapper(str(model.urdf_path), 0, self._urdf_for_control(model))
        self.joint_names = (*self.arm.joints, *self.arm.whole_body_joints)
        self.head_joints = next(iter(profile.heads.values())).gaze_joints if profile.heads else ()
        c = profile.control
        lo, hi, vel = model.limits(self.joint_names + tuple(self.head_joints))
        self.lower = lo + c.position_margin
        self.upper = hi - c.position_margin
        self._limits0 = (self.lower.copy(), self.upper.copy())
        self.vmax = vel * c.velocity_scale
        # the safety layer's braking plan, planned for here too (0: none): a QP step the layer below would
        # rate-limit or brake is not the step the QP thinks it took
        self.accel = np.array([c.acceleration_of(n) for n in self.joint_names])
        self._held = np.zeros(len(self.joint_names))  # the velocities the arm holds (set_state's ``held``)
        for i, n in enumerate(self.joint_names + tuple(self.head_joints)):
            self.robot.set_joint_limits(n, self.lower[i], self.upper[i])
            self.robot.set_velocity_limit(n, self.vmax[i])
        for n, v in profile.postures.get("rest", {}).items():
            if n in self.robot.joint_names():
                self.robot.set_joint(n, v)
        self.robot.update_kinematics()
        self.collision_pairs = self._setup_collisions()
        self._build()

    # ------------------------------------------------------------ set-up
    def _urdf_for_control(self, model) -> str:
        """The URDF without the meshes the controller never looks at.

        Loading ROMEO's 88 Collada meshes takes 0.8 s, most of a replay's start-up;
        the QP needs only the self-collision links' collision meshes (14 of them), and
        of those only their convex hulls (cached, see ``hulls``).
        """
        import xml.etree.ElementTree as ET

        from romeo_sdk.control.hulls import hull_mesh

        arm = self.arm
        keep = set(arm.self_collision_links) | set(arm.self_collision_against) if self.config.self_collision else set()
        root = ET.parse(model.urdf_path).getroot()
        for link in root.findall("link"):
            for v in link.findall("visual"):
                link.remove(v)
            for c in link.findall("collision"):
                if link.get("name") not in keep:
                    link.remove(c)
                    continue
                for mesh in c.iter("mesh"):
                    name = mesh.get("filename", "")
                    if name.startswith("package://"):
                        hull = hull_mesh(model.package_dir / name[len("package://"):])
                        if hull is not None:
                            mesh.set("filename", str(hull))
        return ET.tostring(root, encoding="unicode")

    def _setup_collisions(self) -> list[tuple[str, str]]:
        import pinocchio as pin

        arm = self.arm
        cm = self.robot.collision_model
        names = [g.name for g in cm.geometryObjects]
        cm.removeAllCollisionPairs()
        pairs = []
        if not self.config.self_collision:
            return pairs
        for a in arm.self_collision_links:
            for b in arm.self_collision_against:
                ia, ib = f"{a}_0", f"{b}_0"
                if ia not in names or ib not in names:
                    raise ControlError(f"profile self-collision link '{a if ia not in names else b}' "
                                       "has no collision geometry in the URDF")
                pairs.append((ia, ib))
        for g in cm.geometryObjects:  # convex hulls: GJK distances in microseconds, not BVH meshes
            if any(g.name in p for p in pairs):
                g.geometry.buildConvexRepresentation(False)
                g.geometry = g.geometry.convex
        for ia, ib in pairs:
            cm.addCollisionPair(pin.CollisionPair(names.index(ia), names.index(ib)))
        return pairs

    def _build(self) -> None:
        import placo

        cfg, r = self.config, self.robot
        s = self.solver = placo.KinematicsSolver(r)
        s.mask_fbase(True)
        active = set(self.joint_names) | (set(self.head_joints) if cfg.gaze else set())
        for j in r.joint_names():
            if j not in active:
                s.mask_dof(j)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(True)
        s.dt = self.dt
        T = r.get_T_world_frame(self.arm.tip_frame)
        self.hand = s.add_frame_task(self.arm.tip_frame, T)
        self.hand.configure("hand", "soft", cfg.position_weight, cfg.orientation_weight)
        self.orientation_weight, self.posture_weight = cfg.orientation_weight, cfg.posture_weight
        self.posture = s.add_joints_task()
        self.q_ref = {j: r.get_joint(j) for j in self.joint_names}
        self.posture.set_joints(dict(self.q_ref))
        self.posture.configure("posture", "soft", cfg.posture_weight)
        s.add_regularization_task(cfg.regularization)
        self.collisions = None
        if self.collision_pairs:
            wb = self.profile.whole_body
            self.collisions = s.add_avoid_self_collisions_constraint()
            self.collisions.self_collisions_margin = wb.self_collision_margin
            self.collisions.self_collisions_trigger = wb.self_collision_trigger
            self.collisions.configure("self_collision", "hard")
        self.com = None
        wb = self.profile.whole_body
        if cfg.com_constraint and wb.support_frames and wb.foot_polygon:
            self.support = self._support_polygon()
            self.com = s.add_com_polygon_constraint(self.support, wb.com_margin)
            self.com.configure("com_in_support", "hard")
        self.gaze_task = None
        if cfg.gaze and wb.gaze_frame:
            self.gaze_task = s.add_axisalign_task(wb.gaze_frame, np.array([0.0, 0.0, 1.0]),
                                                  np.array([1.0, 0.0, 0.0]))
            self.gaze_task.configure("gaze", "soft", 0.1)

    def _support_polygon(self) -> np.ndarray:
        """Convex hull (clockwise, base xy) of the feet's corners."""
        import cv2

        wb, r = self.profile.whole_body, self.robot
        pts = []
        for f in wb.support_frames:
            T = r.get_T_world_frame(f)
            for x, y in wb.foot_polygon:
                pts.append((T[:3, :3] @ [x, y, 0.0] + T[:3, 3])[:2])
        hull = cv2.convexHull(np.array(pts, np.float32)).reshape(-1, 2).astype(float)
        area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
        return hull if area < 0 else hull[::-1]  # placo wants it clockwise

    # ------------------------------------------------------------ state
    def set_state(self, q: dict[str, float] | np.ndarray, head: dict[str, float] | None = None,
                  held: np.ndarray | None = None) -> None:
        """Seat the model at the measured joint positions (arm order, or a name mapping). ``held``, the
        velocities the arm holds now, is where the next step's acceleration bounds start from (none:
        at rest)."""
        n = len(self.joint_names)
        held = np.zeros(n) if held is None else np.array(held, dtype=float)
        if held.shape != (n,) or not np.all(np.isfinite(held)):
            raise ControlError(f"held velocities: expected {n} finite values, got {held!r}")
        self._held = held
        self._seat(q, head)

    def _seat(self, q: dict[str, float] | np.ndarray, head: dict[str, float] | None = None) -> None:
        """The model at ``q`` (and ``head``), the held velocities untouched: for the controller's own moves."""
        r = self.robot
        if not isinstance(q, dict):
            q = dict(zip(self.joint_names, np.asarray(q, float), strict=True))
        for n, v in q.items():
            if not math.isfinite(v):
                raise ControlError(f"joint {n} measured as {v}")
            r.set_joint(n, float(v))
        nj = len(self.joint_names)
        for i, n in enumerate(self.head_joints):
            if n in (head or {}):
                v = float(head[n])
                if not math.isfinite(v):
                    raise ControlError(f"joint {n} measured as {v}")
                # the head only shapes collisions here; a reading past its margin would make
                # the QP's limit rows infeasible, so it is seated just inside
                r.set_joint(n, min(self.upper[nj + i], max(self.lower[nj + i], v)))
        r.update_kinematics()

    def T_base_tip(self) -> np.ndarray:
        return self.robot.get_T_world_frame(self.arm.tip_frame).copy()

    def T_base(self, frame: str) -> np.ndarray:
        return self.robot.get_T_world_frame(frame).copy()

    def set_posture_weight(self, weight: float) -> None:
        """How hard the posture reference pulls (default: ``config.posture_weight``, barely at all).

        A caller that has planned a configuration for what comes next (an arc
        the hand must follow) raises it, so the QP's greedy steps drift toward
        that configuration instead of running a joint into its limit.
        """
        if not (math.isfinite(weight) and weight >= 0):
            raise ControlError(f"posture weight must be a finite number >= 0, got {weight}")
        self.posture_weight = float(weight)
        self.posture.configure("posture", "soft", self.posture_weight)

    def set_orientation_weight(self, weight: float | None = None) -> None:
        """How much the hand's orientation counts against its position (``None``: the configured one).

        An open hand backing off a door need not keep its orientation; held to
        it, a wrist at its limits stops the whole retreat.
        """
        w = self.config.orientation_weight if weight is None else weight
        if not (math.isfinite(w) and w >= 0):
            raise ControlError(f"orientation weight must be a finite number >= 0, got {w}")
        self.orientation_weight = float(w)
        self.hand.configure("hand", "soft", self.config.position_weight, self.orientation_weight)

    @contextmanager
    def scoped(self, *, max_linear_speed: float | None = None, return_speed: float | None = None,
               orientation_weight: float | None = None, posture_weight: float | None = None
               ) -> Iterator[WholeBodyController]:
        """Change the controller's settings for one block; however the block is left, they come back.

        A caller that raised the hand's speed for a pull and then failed would
        otherwise leave the next retry, or the abort, moving at the pull's speed.
        Settings changed inside the block (a plan that raises the posture
        weight) are restored as well.
        """
        cfg = self.config
        saved = (cfg.max_linear_speed, cfg.return_speed, self.orientation_weight, self.posture_weight)
        speeds = {"max_linear_speed": max_linear_speed, "return_speed": return_speed}
        for name, value in speeds.items():  # all checked before any is set: a refusal changes nothing
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ControlError(f"{name} must be a finite number >= 0, got {value}")
        try:
            for name, value in speeds.items():
                if value is not None:
                    setattr(cfg, name, float(value))
            if orientation_weight is not None:
                self.set_orientation_weight(orientation_weight)
            if posture_weight is not None:
                self.set_posture_weight(posture_weight)
            yield self
        finally:
            cfg.max_linear_speed, cfg.return_speed = saved[0], saved[1]
            if self.orientation_weight != saved[2]:
                self.set_orientation_weight(saved[2])
            if self.posture_weight != saved[3]:
                self.set_posture_weight(saved[3])

    def hull_points(self, link: str) -> np.ndarray:
        """Vertices (N x 3, in the link's own frame) of the convex hull the QP keeps ``link`` out of
        collision with; empty for a link without one. For callers checking the body against the world."""
        cache = self.__dict__.setdefault("_hulls", {})
        if link not in cache:
            model, pts = self.robot.model, []
            for g in self.robot.collision_model.geometryObjects:
                if g.name.rsplit("_", 1)[0] != link or not hasattr(g.geometry, "points"):
                    continue
                T_link_geom = model.frames[g.parentFrame].placement.inverse() * g.placement
                v = np.asarray(g.geometry.points(), float)
                pts.append(v @ T_link_geom.rotation.T + T_link_geom.translation)
            cache[link] = np.vstack(pts) if pts else np.zeros((0, 3))
        return cache[link]

    def self_collision_gap(self, q: dict[str, float], head: dict[str, float] | None = None) -> float:
        """Smallest distance (m) between the arm's and the body's hulls with the model seated at ``q``.

        For a caller that moves the arm without the QP (a joint-space path to
        rest) and must check that path against the body as the QP would. It
        leaves the model at ``q``: the caller re-seats it (``ArmLoop.sync``).
        +inf where self-collisions are not modelled.
        """
        if self.collisions is None:
            return math.inf
        self._seat(q, head)
        return min((float(d.min_distance) for d in self.robot.distances()), default=math.inf)

    def joint_range(self, name: str) -> tuple[float, float]:
        """A joint's full range here: its URDF limits less the profile's margin (``bound_joint`` narrows it)."""
        names = self.joint_names + tuple(self.head_joints)
        if name not in names:
            raise ControlError(f"'{name}' is not a joint this controller moves ({', '.join(names)})")
        i = names.index(name)
        return float(self._limits0[0][i]), float(self._limits0[1][i])

    def bound_joint(self, name: str, lower: float, upper: float) -> None:
        """Narrow one joint's range for what comes next (never wider than its margined limits).

        A task that knows more than the URDF does (a trunk turn that would swing
        the other arm into an open door) says so here; ``clear_bounds`` undoes it.
        """
        names = self.joint_names + tuple(self.head_joints)
        if name not in names:
            raise ControlError(f"'{name}' is not a joint this controller moves ({', '.join(names)})")
        if not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
            raise ControlError(f"bounds of {name} must be finite with lower <= upper, got {lower}, {upper}")
        i = names.index(name)
        lo0, hi0 = self._limits0
        self.lower[i], self.upper[i] = max(lo0[i], lower), min(hi0[i], upper)
        if self.lower[i] > self.upper[i]:
            self.lower[i] = self.upper[i] = min(max(lower, lo0[i]), hi0[i])
        self.robot.set_joint_limits(name, self.lower[i], self.upper[i])

    def clear_bounds(self) -> None:
        names = self.joint_names + tuple(self.head_joints)
        self.lower, self.upper = self._limits0[0].copy(), self._limits0[1].copy()
        for i, n in enumerate(names):
            self.robot.set_joint_limits(n, self.lower[i], self.upper[i])

    def reset_posture(self, q: dict[str, float] | None = None) -> None:
        """Regularise toward ``q`` (default: the current configuration) from now on."""
        self.q_ref = dict(q) if q is not None else {j: self.robot.get_joint(j) for j in self.joint_names}

    # ------------------------------------------------------------ solving
    def step_twist(self, twist: np.ndarray, gaze_target: np.ndarray | None = None) -> ControlResult:
        """Move the hand by a twist (base frame: linear m/s at the hand, angular rad/s) for one tick."""
        twist = np.asarray(twist, float)
        if twist.shape != (6,) or not np.all(np.isfinite(twist)):
            raise ControlError(f"a twist is 6 finite numbers, got {twist}")
        T = self.T_base_tip()
        goal = T.copy()
        goal[:3, 3] += twist[:3] * self.dt
        goal[:3, :3] = so3_exp(twist[3:] * self.dt) @ T[:3, :3]
        return self._solve(goal, goal, gaze_target)

    def step_pose(self, T_goal: np.ndarray, gaze_target: np.ndarray | None = None,
                  limit_speed: bool = True) -> ControlResult:
        """Move the hand toward ``T_goal`` (base frame), no faster than the configured speeds
        (``limit_speed=False``: ask for all of it this tick, for goals that are one tick ahead)."""
        T_goal = np.asarray(T_goal, float)
        if T_goal.shape != (4, 4) or not np.all(np.isfinite(T_goal)):
            raise ControlError("a goal pose is a finite 4x4 transform")
        if not limit_speed:
            return self._solve(T_goal, T_goal, gaze_target)
        T = self.T_base_tip()
        dp = T_goal[:3, 3] - T[:3, 3]
        w = so3_log(T_goal[:3, :3] @ T[:3, :3].T)
        cfg = self.config
        s = min(1.0, cfg.max_linear_speed * self.dt / max(np.linalg.norm(dp), 1e-12),
                cfg.max_angular_speed * self.dt / max(np.linalg.norm(w), 1e-12))
        step = T.copy()
        step[:3, 3] += s * dp
        step[:3, :3] = so3_exp(s * w) @ T[:3, :3]
        return self._solve(step, T_goal, gaze_target)

    def _solve(self, T_step: np.ndarray, T_goal: np.ndarray, gaze_target) -> ControlResult:
        r = self.robot
        names = self.joint_names
        q_meas = np.array([r.get_joint(n) for n in names])
        h0 = {n: r.get_joint(n) for n in self.head_joints}
        # a joint measured past its (margined) bound (a held door pushes a wrist there) would make
        # the limit rows infeasible. Its bound is moved out to where it is for this solve, less a
        # tick of ``return_speed``: it goes no further, and comes back gently. Solving from the
        # clamped state instead put the model's hand where the real one was not, and the QP swung
        # every joint at its speed limit to undo a correction it had itself made up
        nj = len(names)
        back = self.config.return_speed * self.dt  # what such a joint must come back each tick
        lo = np.minimum(self.lower[:nj], q_meas + back)
        hi = np.maximum(self.upper[:nj], q_meas - back)
        lo, hi = self._plan_bounds(q_meas, lo, hi)
        relaxed = [i for i in range(nj) if lo[i] != self.lower[i] or hi[i] != self.upper[i]]
        for i in relaxed:
            r.set_joint_limits(names[i], float(lo[i]), float(hi[i]))
        try:
            return self._solve_from(q_meas, lo, hi, h0, T_step, T_goal, gaze_target)
        finally:
            for i in relaxed:
                r.set_joint_limits(names[i], float(self.lower[i]), float(self.upper[i]))

    def _plan_bounds(self, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The position bounds of one step, narrowed to what the safety layer's braking plan lets through
        (``safety.velocity_window``, the layer's own rule, over one tick)."""
        a = self.accel
        if not np.any(a > 0.0):
            return lo, hi
        dt = self.dt
        w_lo, w_hi = velocity_window(q, lo, hi, a, dt, dt, self._held, a * dt, back_inside=True)
        return q + w_lo * dt, q + w_hi * dt

    def _solve_from(self, q_meas: np.ndarray, lo: np.ndarray, hi: np.ndarray, h0: dict[str, float],
                    T_step: np.ndarray, T_goal: np.ndarray, gaze_target) -> ControlResult:
        import time

        r = self.robot
        names = self.joint_names
        nj = len(names)
        self.hand.T_world_frame = T_step
        # the posture pull is rate-limited like the hand target: asked for in full every tick,
        # it would outweigh a hand that only moves a millimetre per tick
        self.posture.set_joints({n: q + self.config.posture_rate * (self.q_ref[n] - q)
                                 for n, q in zip(names, q_meas, strict=True)})
        if self.gaze_task is not None and gaze_target is not None:
            cam = r.get_T_world_frame(self.profile.whole_body.gaze_frame)[:3, 3]
            d = np.asarray(gaze_target, float) - cam
            self.gaze_task.targetAxis_world = d / max(np.linalg.norm(d), 1e-9)
        t0 = time.perf_counter()
        try:
            self.solver.solve(True)
        except RuntimeError as e:  # placo's QPError: the hard constraints cannot all hold
            self._seat(dict(zip(names, q_meas, strict=True)), h0)
            return ControlResult(False, names, np.zeros(len(names)), reason=f"QP infeasible: {e}; "
                                 f"active constraints: {', '.join(self._active(q_meas)) or 'none found'}",
                                 solve_s=time.perf_counter() - t0)
        dt_solve = time.perf_counter() - t0
        r.update_kinematics()
        q1 = np.array([r.get_joint(n) for n in names])
        v = (q1 - q_meas) / self.dt
        # the QP's own bounds, enforced again (position first, then speed, which wins): rounding
        # must not cross a limit, and a joint found past one goes no further out
        v = np.clip(v, (lo - q_meas) / self.dt, (hi - q_meas) / self.dt)
        v = np.clip(v, -self.vmax[:nj], self.vmax[:nj])
        head = {n: r.get_joint(n) for n in self.head_joints} if self.gaze_task is not None else {}
        T_tip = self.T_base_tip()
        pe, oe = pose_error(T_tip, T_goal)
        # the distance and CoM checks cost as much as the solve: only look for what blocked the
        # hand when this tick's step fell short by more than a millimetre (or half a degree),
        # and only if someone asks
        sp, so = pose_error(T_tip, T_step)
        short = sp > 1e-3 or so > 1e-2
        why = self._diagnosis(q1, v, {**h0, **head}) if short else self._active(q1, v, geometric=False)
        res = ControlResult(True, names, v, head, pe, oe, solve_s=dt_solve, _limiting=why)
        # leave the model where it was measured; the next tick re-seats it anyway
        self._seat(dict(zip(names, q_meas, strict=True)), h0)
        return res

    def _diagnosis(self, q1: np.ndarray, v: np.ndarray, head: dict[str, float]) -> Callable[[], list[str]]:
        """What limited a step, computed later: seats the model at the step's end, asks, and puts
        the model back exactly as it then is."""
        q1, v, head = q1.copy(), v.copy(), dict(head)

        def diagnose() -> list[str]:
            r = self.robot
            now = {n: r.get_joint(n) for n in (*self.joint_names, *self.head_joints)}
            self._seat(dict(zip(self.joint_names, q1, strict=True)), head)
            try:
                return self._active(q1, v, geometric=True)
            finally:
                self._seat({n: now[n] for n in self.joint_names}, {n: now[n] for n in self.head_joints})
        return diagnose

    def _active(self, q: np.ndarray, v: np.ndarray | None = None, geometric: bool = True) -> list[str]:
        """Constraints at their bound: joint limits, joint speeds, and (``geometric``) collision
        pairs and the CoM."""
        out = []
        for i, name in enumerate(self.joint_names):
            if q[i] <= self.lower[i] + 1e-3 or q[i] >= self.upper[i] - 1e-3:
                out.append(f"{name} at its position limit")
            elif v is not None and abs(v[i]) >= self.vmax[i] * 0.999:
                out.append(f"{name} at its velocity limit")
        if geometric and self.collisions is not None:
            for d in self.robot.distances():
                if d.min_distance <= self.profile.whole_body.self_collision_margin + 0.002:
                    cm = self.robot.collision_model.geometryObjects
                    out.append(f"self-collision {cm[d.objA].name[:-2]}/{cm[d.objB].name[:-2]} "
                               f"at {1000 * d.min_distance:.0f} mm")
        if geometric and self.com is not None:
            c = self.robot.com_world()[:2]
            if _inside_distance(self.support, c) <= self.profile.whole_body.com_margin + 1e-3:
                out.append("centre of mass at the support polygon's margin")
        return out


def _inside_distance(poly: np.ndarray, p: np.ndarray) -> float:
    """Distance from p to the boundary of a convex polygon, either winding (negative outside)."""
    nxt = np.roll(poly, -1, axis=0)
    area = np.sum(poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1])
    e = nxt - poly
    inward = np.sign(area or 1.0) * np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    return float(np.min(np.sum((p - poly) * inward, axis=1)))
