"""DoorOpeningApp: the 2017 door sequence as an explicit state machine on ``romeo_sdk`` interfaces.

Phases (each ends on a check from the robot's own sensors, never ground truth):

=========  ===============================================  ==========================
phase      what it does                                     its closing check
=========  ===============================================  ==========================
look       head to the profile's look posture               head error < 4 deg
localize   perceive the handle until frames agree           estimate ok, confident
approach   arm to ready, then hand to the pre-grasp pose     QP reached it
pbvs       servo the hand onto ``handle ∘ pre-grasp``        1 mm-level convergence
over       palm over the grip                               reached
grasp      close while pressing on the grip                 aperture stalls on the grip
unlatch    turn the lever about its perceived axis          lever angle (perceived)
pull       tug, then swing along the door's arc             door-plane angle (perceived)
release    open the hand                                    aperture open
retract    hand off the door, arm to rest                   joints at rest
=========  ===============================================  ==========================

With ``close``: ``close_approach``, ``close_grasp``, ``push`` back along the arc,
``close_release`` and ``close_retract``.

Failures: a grasp that misses or slips goes back to ``over`` (bounded by
``grasp_retries``); a door that does not move after the tug is turned once
more, then the app releases and aborts. An abort always stops the arm, opens
the hand and backs away from the door with kinematics only: a lost handle or
an unreachable pose never leads to motion aimed at a guess.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable

import numpy as np

from romeo_sdk.control.ik import KinematicIK
from romeo_sdk.control.motion import ArmLoop
from romeo_sdk.control.pbvs import PBVSConfig, servo
from romeo_sdk.control.posture import drive_to
from romeo_sdk.control.whole_body import ControlResult
from romeo_sdk.errors import RomeoError
from romeo_sdk.geometry import make_T, pose_error, so3_log
from romeo_sdk.parts.camera import T_frame_optical
from romeo_sdk.perception import make_localizer

from .config import DoorAppConfig
from .door_meter import DoorAngleMeter, DoorMeterConfig, DoorReading
from .episode import EpisodeResult, PhaseError, PhaseRecord
from .geometry import DoorGeometry, angle_between, rotation_about_line

OPEN_PHASES = ("look", "localize", "approach", "pbvs", "over", "grasp", "unlatch", "pull", "release", "retract")
CLOSE_PHASES = ("close_approach", "close_grasp", "push", "close_release", "close_retract")

PhaseHook = Callable[[str, str, str], None]  # (phase, event start|ok|failed|retry, detail)


def _reason_kind(reason: str) -> str:
    """A localizer reason without its numbers, so the most frequent one can be reported."""
    import re

    return re.sub(r"[-+]?\d+(\.\d+)?", "#", reason)


def _screw_axis(T0: np.ndarray, T1: np.ndarray, n_prior: np.ndarray, c_prior: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The line a rigid motion from ``T0`` to ``T1`` turns about: its direction and the point nearest ``c_prior``.

    For a pure rotation, ``(I - R) c = p1 - R p0`` holds for every point ``c``
    of the axis; least squares gives the one nearest the origin, moved along
    the axis to the one nearest the prior. The direction keeps the sign of
    ``n_prior``.
    """
    R = T1[:3, :3] @ T0[:3, :3].T
    w = so3_log(R)
    th = float(np.linalg.norm(w))
    if th < 1e-6:
        return n_prior, c_prior
    n = w / th * (1.0 if w @ n_prior >= 0 else -1.0)
    c = np.linalg.lstsq(np.eye(3) - R, T1[:3, 3] - R @ T0[:3, 3], rcond=None)[0]
    return n, c + n * float(n @ (c_prior - c))


class DoorOpeningApp:
    def __init__(self, robot, config: DoorAppConfig | None = None, on_phase: PhaseHook | None = None,
                 before_phase: Callable[[str], None] | None = None, on_tick: Callable[[str], None] | None = None
                 ) -> None:
        self.robot = robot
        self.cfg = config or DoorAppConfig()
        self._use_arm(self.cfg.arm or next(iter(robot.profile.arms)))
        self.head = next(iter(robot.heads.values()), None)
        self.camera = next(iter(robot.cameras.values()))
        self.clock = robot.clock
        self.on_phase = on_phase
        self.before_phase = before_phase  # --step: wait for a key press
        self.on_tick = on_tick  # called every control tick with the phase name (tests inject faults here)
        self.localizer = make_localizer("ours", **self.cfg.perception)
        self.loop: ArmLoop | None = None
        self.door: DoorGeometry | None = None
        self.phase = ""
        self.T_grasp_closed: np.ndarray | None = None
        self.door_angle: float | None = None
        self.hinge_radius = self.cfg.hinge_radius_guess
        self.grasp_attempts = 0
        self.turn_attempts = 0
        self.turned = 0.0
        self.unturned_by = 0.0  # rad the lever was let back after the latch
        self.turn_plan = self.cfg.turn_angle  # rad the unlatch turns the lever (the plan may shorten it)
        self.grip_fraction = self.cfg.grip_fraction
        self.q_plan: list[dict[str, float]] = []
        self.closed_door: DoorGeometry | None = None  # the handle as perceived on the closed door (for --close)
        # closing by pressing: the fist's orientation, the panel point (closed door) and how far the fist
        # reaches past the tip toward the door; None while the close holds the handle
        self.press: tuple[np.ndarray, np.ndarray, float] | None = None
        self.q_press: list[dict[str, float]] = []
        self.fist = False  # the hand closed empty: _panel_gaps checks the fist's box, not the open fingers
        self.off_grip = False  # ... and that the hand (fist or open) keeps off the grip on its way to rest
        self.ik = KinematicIK(robot.model, margin=self.cfg.plan_margin)

    def _use_arm(self, name: str) -> None:
        """Use arm ``name`` and its hand from now on (before anything has moved it)."""
        prof = self.robot.profile
        if name not in self.robot.arms:
            raise RomeoError(f"the door app's arm '{name}': robot '{prof.name}' has the arms "
                             f"{', '.join(self.robot.arms)}")
        self.arm_name = name
        self.arm = self.robot.arms[name]
        self.hand_name = self.cfg.hand or prof.hand_of(name)
        self.hand = self.robot.grippers[self.hand_name]
        self.grip_spec = prof.grippers[self.hand_name]
        self.grip_center = np.asarray(self.grip_spec.grasp_region_center, float)
        # the configuration's hand yaws are the profile's reference hand's: on its mirror image the
        # same grasp, mirrored, has the yaw negated
        self.yaw_sign = self.arm.spec.mirror_sign
        self.tilt, self.yaw = self.cfg.palm_tilt, self.cfg.palm_yaw * self.yaw_sign
        self.loop = None

    def _arms_to_try(self) -> list[str]:
        """The arm in use, then (when the configuration names none) the profile's other arms with a side."""
        if self.cfg.arm is not None:
            return [self.arm_name]
        return [self.arm_name] + [n for n, a in self.robot.profile.arms.items() if n != self.arm_name and a.side]

    def _arm_for_hinge(self) -> None:
        """With no arm configured, the arm on the perceived hinge's side.

        The handle's arc on a door opened toward the robot then runs away from
        the body, where the arm can follow it: the right arm opened 0.42 of
        right-hinge doors and 0.16 of left-hinge ones, where the arc crosses in
        front of the chest and the trunk turn that would help swings the body
        into the panel.
        """
        if self.cfg.arm is not None or self.door is None:
            return
        side = "left" if self.door.toward_hinge[1] > 0 else "right"  # base y is the robot's left
        match = [n for n, a in self.robot.profile.arms.items() if a.side == side]
        if match and match[0] != self.arm_name:
            self._use_arm(match[0])

    # ============================================================ running
    def run(self, close: bool = False) -> EpisodeResult:
        t_sim0, t_wall0 = self.clock.now(), time.perf_counter()
        result = EpisodeResult(success=False, door_angle_rad=None)
        order = list(OPEN_PHASES) + (list(CLOSE_PHASES) if close else [])
        # what `romeo replay` needs to re-run it
        self.robot.events.add_metadata("romeo.app", {"app": "door_opening", "close": "true" if close else "false",
                                                     "config": self.cfg.to_json()})
        i = 0
        try:
            while i < len(order):
                name = order[i]
                nxt = self._run_phase(name, result)
                i = order.index(nxt) if nxt is not None else i + 1
                if name == "retract":
                    result.success = True
                    result.door_angle_rad = self.door_angle
            if close:
                result.close_success = True
                result.close_angle_rad = self.door_angle
        except PhaseError as e:
            result.failure_reason, result.failed_phase = e.reason, self.phase
            if self.phase in CLOSE_PHASES:
                result.close_success = False
                result.close_angle_rad = self.door_angle
            self._abort(e.reason)
        finally:
            if self.loop is not None:  # the door's bounds on the body end with the episode
                self.loop.wbc.clear_bounds()
            self.ik.bounds.clear()
        result.sim_time_s = self.clock.now() - t_sim0
        result.wall_time_s = time.perf_counter() - t_wall0
        return result

    def _run_phase(self, name: str, result: EpisodeResult) -> str | None:
        """Run one phase; a retryable failure returns the phase to go back to."""
        if self.before_phase is not None:
            self.before_phase(name)
        self.phase = name
        self._event(name, "start", "")
        t0, w0 = self.clock.now(), time.perf_counter()
        try:
            detail = getattr(self, f"_phase_{name}")() or ""
        except PhaseError as e:
            back = self._recovery(name, e)
            outcome = "retry" if back else "failed"
            result.phases.append(PhaseRecord(name, outcome, self.clock.now() - t0, time.perf_counter() - w0,
                                             e.reason))
            self._event(name, outcome, e.reason)
            if back is None:
                raise
            return back
        except RomeoError as e:  # a library refused (bad command, lost connection): abort, never push on
            result.phases.append(PhaseRecord(name, "failed", self.clock.now() - t0, time.perf_counter() - w0,
                                             str(e)))
            self._event(name, "failed", str(e))
            raise PhaseError(f"{type(e).__name__}: {e}") from e
        result.phases.append(PhaseRecord(name, "ok", self.clock.now() - t0, time.perf_counter() - w0, detail))
        self._event(name, "ok", detail)
        return None

    def _recovery(self, name: str, e: PhaseError) -> str | None:
        """Where a failed phase may go back to, within the retry budget; ``None`` aborts."""
        if not e.retry:
            return None
        if name in ("grasp", "unlatch", "close_grasp") and self.grasp_attempts < self.cfg.grasp_retries:
            self.grasp_attempts += 1
            self._let_go()
            return "close_approach" if name == "close_grasp" else "over"
        if name == "pull" and self.turn_attempts < 1 and self.turned < self.turn_plan - self.cfg.turn_agree:
            # the lever may not have reached its unlock angle: turn once more; a lever that was
            # turned all the way and a door that still does not move is locked: abort
            self.turn_attempts += 1
            return "unlatch"
        return None

    def _event(self, phase: str, event: str, detail: str) -> None:
        self.robot.events.log_event(f"phase {phase} {event}{': ' + detail if detail else ''}", self.clock.now(),
                                    level="WARNING" if event in ("failed", "retry") else "INFO", name="door_app")
        if self.on_phase is not None:
            self.on_phase(phase, event, detail)

    def _tick(self) -> None:
        if self.on_tick is not None:
            self.on_tick(self.phase)

    # ============================================================ helpers
    def _loop(self) -> ArmLoop:
        if self.loop is None:
            self.loop = ArmLoop(self.robot, arm=self.arm_name)
        return self.loop

    def _frame(self, resolution: str | None = None):
        self.camera.set_resolution(resolution or self.cfg.resolution)
        return self.camera.read()

    def _holding(self) -> bool:
        return self.hand.aperture() > self.cfg.holding_min_aperture

    def _check_grasp(self) -> None:
        if not self._holding():
            self.arm.stop()
            raise PhaseError(f"grasp lost: the hand closed to {self.hand.aperture():.2f} "
                              f"(holding needs > {self.cfg.holding_min_aperture})", retry=True)

    def _move(self, T_goal: np.ndarray, what: str, timeout: float | None = None,
              tol_pos: float = 0.003) -> None:
        rep = self._loop().move_to(T_goal, timeout=timeout or self.cfg.move_timeout_s, tol_pos=tol_pos,
                                   tol_rot=math.radians(2.0))
        self._tick()
        if not rep.ok:
            raise PhaseError(f"{what}: {rep.outcome} ({rep.reason or f'{1000 * rep.position_error:.0f} mm off'})")

    def _ik_move(self, T_goal: np.ndarray, what: str, timeout: float = 3.0, rot_weight: float = 1.0,
                 tol: tuple[float, float] = (0.004, math.radians(3))) -> None:
        """Hand to ``T_goal`` by a joint-space move to an IK solution from where the arm is now.

        Used while nothing is held: a short joint-space move cannot stall on a
        wrist limit the way a greedy Cartesian step can, and the IK says up
        front whether the pose is reachable at all.
        """
        self.ik.set(self._arm_q())
        tip = self._loop().wbc.arm.tip_frame
        self.ik.reach(tip, self.arm.joint_names, T_goal, rot_weight=rot_weight, iterations=300)
        pe, oe = pose_error(self.ik.T_base(tip), T_goal)
        if pe > tol[0] or oe > tol[1]:
            raise PhaseError(f"{what}: out of reach ({1000 * pe:.0f} mm, {math.degrees(oe):.0f} deg short)")
        q_goal = self.ik.positions(self.arm.joint_names)
        guard = None
        if (self.door_angle or 0.0) > 0.05 and self.closed_door is not None:
            # beside an open door, stop before the arm or the hand would enter the perceived panel
            door, self.door = self.door, self.closed_door
            floor = np.minimum(0.0, self._panel_gaps(self._arm_q())) - 0.005
            self.door = door

            def guard(_t: float) -> None:
                door, self.door = self.door, self.closed_door
                try:
                    inside = np.any(self._panel_gaps(self._arm_q()) < floor)
                finally:
                    self.door = door
                if inside:
                    self.arm.stop()
                    raise PhaseError(f"{what}: the way there would enter the open panel; the arm stopped")
        if not drive_to(self.arm, self.clock, q_goal, timeout=timeout, tolerance=0.004, on_tick=guard):
            # what counts is the hand: a joint a fraction of a degree short may leave it on its goal
            # (eval door 12: the wrist roll 0.4 deg short)
            pe, oe = pose_error(self._loop().sync(), T_goal)
            if pe > tol[0] or oe > tol[1]:
                st = self.arm.state()
                err = {n: q_goal[n] - q for n, q in zip(st.names, st.position, strict=True)}
                worst = max(err, key=lambda n: abs(err[n]))
                raise PhaseError(f"{what}: the arm did not get there in {timeout:.0f} s "
                                 f"({worst} {math.degrees(err[worst]):+.1f} deg short)")
        self._tick()

    def _follow(self, goal: Callable[[float], np.ndarray], duration: float, check: Callable[[], None],
                patient: bool = False, keep_up: float | None = None, max_lag: float | None = None,
                yield_room: float = 0.0) -> float:
        """Track a moving hand goal (one tick ahead) for ``duration`` s of path time, checking every tick.

        ``patient``: the path's clock runs only while the hand keeps up, so a
        hand that falls behind (a joint at its speed limit, a lever that
        resists) is waited for, never chased at full speed; one that falls
        ``follow_max_lag`` behind stops the move. Otherwise (a lever that its
        own spring returns, the hand only along) the path runs on time.

        ``yield_room`` (rad): the move ends where a joint runs against its
        command toward a limit this near (see ``_back_driven``). Returns the
        path time reached.
        """
        loop = self._loop()
        keep_up = self.cfg.follow_keep_up if keep_up is None else keep_up
        max_lag = self.cfg.follow_max_lag if max_lag is None else max_lag
        s, t_end = 0.0, self.clock.now() + 3.0 * duration  # path time; a bound on the wait
        against: dict[str, int] = {}  # ticks each joint has run against its command
        while s < duration:
            T_now = loop.sync()
            lag = float(np.linalg.norm(goal(s)[:3, 3] - T_now[:3, 3]))
            if patient and (lag > max_lag or self.clock.now() > t_end):
                self.arm.stop()
                raise PhaseError(f"the hand fell {1000 * lag:.0f} mm behind its path at {s:.1f} of "
                                 f"{duration:.1f} s", retry=True)
            if lag < keep_up or not patient:
                s = min(duration, s + loop.dt)
            res = loop.wbc.step_pose(goal(s), limit_speed=False)
            if not res.ok:
                self.arm.stop()
                raise PhaseError(f"the QP refused the move: {res.reason}")
            loop.send(res)
            self._tick()
            check()
            if yield_room > 0 and self._back_driven(res, against, yield_room):
                break
        self.arm.stop()
        return s

    def _back_driven(self, res: ControlResult, against: dict[str, int], room: float) -> str:
        """The joint that has run against its command for ``backdrive_ticks`` ticks in a row, or ``""``.

        Through a held handle, the arm, the lever and the door close a loop: a
        command the loop cannot follow exactly (the perceived lever axis a few
        millimetres off) is fought out between the servos, and the weakest, a
        wrist joint, gives way and runs backward, while the QP, seeing it lag,
        drives the others harder. On eval door 125 the wrist roll, commanded
        -1 rad/s, ran up to +3.5 rad/s and past its limit. Stopping there ends
        the fight; where the move stands is kept.
        """
        st = self.arm.state()
        v = dict(zip(st.names, st.velocity, strict=True))
        cmd = dict(zip(res.joint_names, res.velocities, strict=False))
        q = dict(zip(st.names, st.position, strict=True))
        wbc = self._loop().wbc
        hit = ""
        for j in self.arm.joint_names:
            c, m = cmd.get(j, 0.0), v.get(j, 0.0)
            lo, hi = wbc.joint_range(j)
            left = (hi - q[j]) if m > 0 else (q[j] - lo)  # to the limit it is driven toward
            if (abs(c) > self.cfg.backdrive_cmd and m * c < 0 and abs(m) > self.cfg.backdrive_speed
                    and left < room):
                against[j] = against.get(j, 0) + 1
                if against[j] >= self.cfg.backdrive_ticks and not hit:
                    hit = j
            else:
                against[j] = 0
        return hit

    def _grasp_pose(self, door: DoorGeometry, tilt: float | None = None, yaw: float | None = None) -> np.ndarray:
        tilt = self.tilt if tilt is None else tilt
        yaw = self.yaw if yaw is None else yaw
        return door.grasp_pose(self.grip_fraction, tilt, self.grip_center, yaw)

    def _clearance(self, T_tip: np.ndarray) -> float:
        """Smallest distance of the pre-shaped hand in front of the (closed) door face at ``T_tip``."""
        pts = np.asarray(self.grip_spec.preshape_points, float).reshape(-1, 3)
        if len(pts) == 0:
            return math.inf
        P = pts @ T_tip[:3, :3].T + T_tip[:3, 3]
        return float(np.min((P - self.door.axis_point) @ self.door.normal))

    def _plan(self, arc: tuple[float, ...] | None = None, turn: bool = True, back: float | None = None) -> str:
        """Choose the hand's orientation on the grip so that grasp, turn and pull are all reachable.

        For each candidate (tilt about the grip, yaw about the palm normal) the
        IK walks the whole task in order: pre-grasp, over, grasp, the turned
        lever, the door swung along the arc (the hinge distance guessed). The
        candidate that gets furthest, then with the smallest error, wins; its
        joint solutions seed the arm's approach and the QP's posture.
        """
        cfg, d = self.cfg, self.door
        ik = self.ik
        start = {**self._arm_q(), **self._posture("ready")}
        tip = self._loop().wbc.arm.tip_frame
        joints = self.arm.joint_names
        best, family_of_best = None, 0
        arc = cfg.plan_arc if arc is None else arc
        back = cfg.pregrasp_back if back is None else back
        n_poses = 3 + int(turn) + len(arc)
        c0 = np.asarray(self.grip_spec.grasp_region_center, float)
        half = np.asarray(self.grip_spec.grasp_region_half_extents, float)
        turn_angles = (cfg.turn_angle, *cfg.plan_short_turns)
        seeds = [start] + [{**start, **q} for q in self._seed_postures()]
        # the usual hand (fingers into the door) from every seed first, then the hand turned over
        ys = self.yaw_sign
        families = [((0.0,), cfg.plan_tilts, tuple(ys * y for y in cfg.plan_yaws)),
                    (cfg.plan_flipped_palm_gaps, cfg.plan_flipped_tilts, tuple(ys * y for y in cfg.plan_flipped_yaws))]
        candidates = ((k, seed, frac, depth, gap, tilt, yaw) for k, (gaps, tilts, yaws) in enumerate(families)
                      for seed, frac, depth, gap, tilt, yaw in itertools.product(
                          seeds, cfg.plan_grip_fractions, cfg.plan_finger_depths, gaps, tilts, yaws))
        for family, seed, frac, depth, gap, tilt, yaw in candidates:
            if family and family_of_best == 0 and best is not None and best[0][0] == n_poses:
                break  # the usual hand reaches the whole task (if with a shorter turn): keep it
            # the grip may sit further out along the fingers and from the palm, within the grasp region
            c = c0 + np.array([min(depth, half[0] * 0.8), min(gap, half[1] * 0.8), 0.0])
            T_g = d.grasp_pose(frac, tilt, c, yaw)
            T_over = DoorGeometry.offset_pose(T_g, palm_out=cfg.over_height)
            if min(self._clearance(T_over), self._clearance(T_g)) < cfg.finger_clearance:
                continue
            T_pre = DoorGeometry.offset_pose(T_over, toward=d.normal, distance=back)
            # the turned lever: the full turn, else the largest shorter one in reach (a lever that
            # unlatches early still opens; one that needs more tells at the tug)
            turns = [[d.turn(a) @ T_g for a in turn_angles]] if turn else []
            # the pull holds the lever back at rest once the latch is clear (see _phase_pull)
            poses = [[T_pre], [T_over], [T_g], *turns, *[[d.swing(a, self.hinge_radius) @ T_g] for a in arc]]
            ik.set(seed)
            sols, reached, worst, turned = [], 0, 0.0, 0.0
            for options in poses:
                for k, T in enumerate(options):
                    if k:  # a shorter turn starts again from the grasp
                        ik.set(sols[-1])
                    ik.reach(tip, joints, T, rot_weight=1.0, iterations=150)
                    pe, oe = pose_error(ik.T_base(tip), T)
                    if pe <= 0.004 and oe <= math.radians(3):
                        break
                else:
                    break
                if len(options) > 1:
                    turned = turn_angles[k]
                sols.append(ik.positions(joints))
                reached += 1
                worst = max(worst, pe + 0.01 * oe)
            key = (reached, turned, -worst)
            if best is None or key > best[0]:
                best, family_of_best = (key, frac, c, tilt, yaw, sols), family
            if reached == n_poses and turned == (cfg.turn_angle if turn else 0.0):
                break
        if best is None:
            raise PhaseError(f"the open hand cannot fit between the grip and the door "
                             f"(stand-off {100 * d.standoff:.1f} cm) in any planned orientation")
        (reached, turned, _), self.grip_fraction, self.grip_center, self.tilt, self.yaw, sols = best
        if turn:
            self.turn_plan = turned or self.cfg.turn_angle
        if reached < 3:
            raise PhaseError(f"no hand orientation reaches the grip (best: {reached} of the first poses)")
        if turn and reached == 3:
            # never grasp a lever the arm cannot turn: the QP would swing the arm through another
            # configuration while the hand holds the handle, and the turn would fail anyway
            raise PhaseError(f"the grip is in reach but no planned orientation can turn the lever "
                             f"(not even {math.degrees(min(turn_angles)):.0f} deg)")
        self.q_plan = sols
        short = (f", the lever turned {math.degrees(self.turn_plan):.0f} deg (the full turn is out of reach)"
                 if turn and turned and self.turn_plan < self.cfg.turn_angle else "")
        return (f"grip at {self.grip_fraction:.2f} of the lever, {100 * self.grip_center[0]:.1f} cm along the "
                f"fingers, hand tilt {math.degrees(self.tilt):.0f} deg, "
                f"yaw {math.degrees(self.yaw):.0f} deg: {reached} of {n_poses} task poses reachable{short}")

    def _over_pose(self, door: DoorGeometry) -> np.ndarray:
        return DoorGeometry.offset_pose(self._grasp_pose(door), palm_out=self.cfg.over_height)

    def _pregrasp_pose(self, door: DoorGeometry, back: float | None = None) -> np.ndarray:
        back = self.cfg.pregrasp_back if back is None else back
        return DoorGeometry.offset_pose(self._over_pose(door), toward=door.normal, distance=back)

    def _posture(self, name: str) -> dict[str, float]:
        """The arm's joints in its posture of role ``name`` (see ``ArmSpec.postures``)."""
        post = self.robot.profile.postures.get(self.arm.spec.posture_name(name), {})
        return {j: post.get(j, 0.0) for j in self.arm.joint_names}

    def _seed_postures(self) -> list[dict[str, float]]:
        """The arm's joints in each of ``plan_seed_postures`` the profile has (for this arm)."""
        postures, spec = self.robot.profile.postures, self.arm.spec
        return [{j: v for j, v in postures[spec.posture_name(n)].items() if j in self.arm.joint_names}
                for n in self.cfg.plan_seed_postures if spec.posture_name(n) in postures]

    # ============================================================ phases
    def _phase_look(self) -> str:
        return self._look(0.0)

    def _look(self, pan: float, arm: str | None = None) -> str:
        """Head to the look posture of ``arm`` (the one in use), panned by ``pan`` rad on its first joint."""
        if self.head is None:
            return "no head: the camera looks where it is mounted"
        spec = self.robot.profile.arms[arm or self.arm_name]
        look = self.robot.profile.postures.get(spec.posture_name("look_door"), {})
        targets = {j: v for j, v in look.items() if j in self.head.joint_names}
        first = self.head.joint_names[0]
        targets[first] = targets.get(first, 0.0) + pan
        return self._head_to(targets)

    def _look_at(self, target: np.ndarray) -> str:
        """Head turned so the camera's optical axis points at ``target`` (base frame).

        The trunk turn that helped the pull also turned the camera; back at
        rest, the look posture alone may no longer show the swung panel.
        """
        if self.head is None:
            return "no head: the camera looks where it is mounted"
        cam = next(iter(self.robot.profile.cameras.values()))
        self.ik.set({**self._arm_q(), **self._head_q()})
        aimed = next(iter(self.robot.profile.heads.values())).aim_joints
        self.ik.aim(cam.frame, T_frame_optical(cam), aimed, np.asarray(target, float))
        q_head = self.ik.positions(aimed)
        if self.door_angle:
            # the head turned toward a door opened toward the robot must not meet its panel
            body = tuple(self.arm.spec.self_collision_against)
            arm = self._arm_q()
            now = self._panel_gaps(arm, body)
            there = self._panel_gaps({**arm, **q_head}, body)
            if np.any(there < np.minimum(self.cfg.body_panel_margin, now - 0.005)):
                raise PhaseError("turning the head to the panel would bring it against the panel")
        return self._head_to(q_head)

    def _head_to(self, targets: dict[str, float]) -> str:
        q_set = self.head.set_targets(targets, speed=0.3)
        names = list(self.head.joint_names)
        goal = np.asarray(q_set, float)  # as the safety layer clamped it
        t0 = self.clock.now()
        while True:
            q = self.head.state().position
            err = float(np.max(np.abs(q - goal)))
            if err < self.cfg.head_tolerance:
                return f"head within {math.degrees(err):.1f} deg of {names[0]} {goal[0]:+.2f} rad"
            if self.clock.now() - t0 > self.cfg.head_settle_s:
                raise PhaseError(f"the head did not reach its target ({math.degrees(err):.1f} deg off)")
            self.clock.sleep(0.05)
            self._tick()

    def _phase_localize(self) -> str:
        """Localize; with no handle in view, pan the head (bounded) and look again."""
        reasons: list[str] = []
        views = [(pan, arm) for pan in self.cfg.look_pans for arm in self._arms_to_try()]
        for k, (pan, arm) in enumerate(views):
            if k > 0:
                where = f" toward the {self.robot.profile.arms[arm].side or arm} side" if arm != views[0][1] else ""
                self._event("localize", "note", f"nothing usable in view; head{where}, panned by {pan:+.2f} rad")
                self._look(pan, arm)
            done = self._localize_here(reasons)
            if done is not None:
                self._arm_for_hinge()
                return f"{done}; {self.arm_name}" if self.cfg.arm is None else done
        why = max(set(reasons), key=reasons.count) if reasons else "estimates did not agree"
        raise PhaseError(f"no handle found in {len(views)} head poses: {why}")

    def _localize_here(self, reasons: list[str]) -> str | None:
        self.localizer.reset()
        last, agree = None, 0
        for _ in range(self.cfg.localize_max_frames):
            frame = self._frame()
            est = self.localizer.localize(frame)
            self.clock.sleep(0.05)
            self._tick()
            if not est.ok or est.confidence < self.cfg.min_confidence:
                reasons.append(_reason_kind(est.reason or est.status.value))
                agree, last = 0, None
                continue
            T = frame.T_base_camera @ est.T_camera_handle
            near = last is not None and np.linalg.norm(T[:3, 3] - last[:3, 3]) < self.cfg.localize_agree_m
            agree = agree + 1 if near else 1
            last = T
            if agree >= self.cfg.localize_frames:
                up = np.array([0.0, 0.0, 1.0])
                self.door = DoorGeometry(T, float(est.length), float(est.standoff), up)
                self._log_tf("handle_estimate", T)
                return est.summary(timing=False)
        return None

    def _phase_approach(self) -> str:
        plan = self._plan()
        self._open_hand(self.grip_spec.preshape_aperture)
        # joint space to the planned pre-grasp configuration (the hand stays 10 cm off the door),
        # then the QP, attracted to the planned grasp configuration, for the last few cm
        if not drive_to(self.arm, self.clock, self.q_plan[0], timeout=5.0, tolerance=0.02):
            raise PhaseError("the arm did not reach the planned pre-grasp configuration")
        self._tick()
        loop = self._loop()
        loop.sync()
        loop.wbc.reset_posture(self.q_plan[min(2, len(self.q_plan) - 1)])
        self._move(self._pregrasp_pose(self.door), "pre-grasp pose", tol_pos=0.01)
        return plan

    def _phase_pbvs(self) -> str:
        """Servo to ``handle ∘ pre-grasp`` with the handle re-perceived a few times a second."""
        period, state = 0.2, {"t": -1.0}

        def goal() -> np.ndarray:
            now = self.clock.now()
            if now - state["t"] >= period:
                state["t"] = now
                frame = self._frame()
                est = self.localizer.localize(frame)
                if est.ok:
                    T = frame.T_base_camera @ est.T_camera_handle
                    self.door = DoorGeometry(T, self.door.length, self.door.standoff, self.door.up)
            self._tick()
            return self._pregrasp_pose(self.door)

        cfg = PBVSConfig(tol_position=self.cfg.pbvs_tolerance_m, tol_rotation=self.cfg.pbvs_tolerance_rad,
                         timeout=self.cfg.pbvs_timeout_s)
        rep = servo(self._loop(), goal, cfg)
        if not rep.ok and rep.position_error > 0.01:
            raise PhaseError(f"PBVS did not converge: {rep.outcome}, {1000 * rep.position_error:.0f} mm off "
                              f"{rep.reason}")
        self._log_tf("handle_estimate", self.door.T_base_handle)
        self._log_door(0.0)
        return f"{rep.outcome} at {1000 * rep.position_error:.1f} mm, {math.degrees(rep.orientation_error):.1f} deg"

    def _phase_over(self) -> str:
        self._open_hand(self.grip_spec.preshape_aperture)
        self._ik_move(self._over_pose(self.door), "over the handle")
        return "palm over the grip"

    def _phase_grasp(self) -> str:
        T_g = self._grasp_pose(self.door)
        self._ik_move(T_g, "onto the grip")
        self.hand.set_aperture(0.0, speed=1.0)
        # never press the fingers into the door: only what the clearance leaves
        depth = max(0.0, min(self.cfg.grasp_press, self._clearance(T_g) - 0.004))
        press = DoorGeometry.offset_pose(T_g, palm_out=-depth)
        # press onto the grip only until the fingers start to wrap it (the 2017 "grasp while moving
        # toward the door"); pushing on after the grip is held would force the wrist past its limits
        self._follow(lambda t: press, 0.4, lambda: None)
        self.clock.sleep(0.9)
        if not self._holding():
            raise PhaseError(f"the hand closed on nothing (aperture {self.hand.aperture():.2f})", retry=True)
        self.T_grasp = self._loop().sync()
        if self.T_grasp_closed is None:
            self.T_grasp_closed = self.T_grasp.copy()
        return f"holding at aperture {self.hand.aperture():.2f}"

    def _phase_unlatch(self) -> str:
        angle = self.turn_plan
        T0 = self._loop().sync()
        d = self.door
        self._posture_toward(d.turn(angle) @ T0)
        self._turn_lever(angle, T0)
        self._loop().wbc.set_posture_weight(self._loop().wbc.config.posture_weight)
        # the lever angle, as perceived; the held hand's turn when the hand hides the lever
        frame = self._frame()
        est = self.localizer.localize(frame)
        T_now = self._loop().sync()
        fk_turn = abs(angle_between(T0[:3, 0], T_now[:3, 0], d.normal))
        source, turned = "hand", fk_turn
        if est.ok and est.track.value == "tracking" and "occlu" not in est.reason:
            x = (frame.T_base_camera @ est.T_camera_handle)[:3, 0]
            seen = abs(angle_between(d.lever_dir, x, d.normal))
            # a lever half hidden by the hand can fit short; trust it only where it agrees with the hand
            if abs(seen - fk_turn) < self.cfg.turn_agree:
                turned, source = seen, "perceived lever"
            else:
                source = f"hand; the half-hidden lever looked {math.degrees(seen):.0f} deg"
        self._check_grasp()
        self.turned = fk_turn
        if turned < self.cfg.turn_check_share * angle:
            raise PhaseError(f"the lever turned only {math.degrees(turned):.0f} of {math.degrees(angle):.0f} deg "
                              f"({source})", retry=True)
        return f"lever turned {math.degrees(turned):.0f} deg ({source})"

    def _turn_lever(self, angle: float, T0: np.ndarray) -> float:
        """Turn the held lever down by ``angle`` about its axis (see ``_rotate_held``); raises if it stalls short."""
        d = self.door
        turned, why = self._rotate_held(d.normal * d.turn_sign(), d.axis_point, angle, T0, self.cfg.turn_time_s)
        if why and turned < self.cfg.turn_check_share * angle:
            raise PhaseError(f"the lever turned only {math.degrees(turned):.0f} of {math.degrees(angle):.0f} deg "
                             f"({why})", retry=True)
        return turned

    def _rotate_held(self, axis: np.ndarray, point: np.ndarray, angle: float, T0: np.ndarray, duration: float,
                     yield_room: float = 0.0) -> tuple[float, str]:
        """Rotate the held hand by ``angle`` (> 0) about the line (``axis``, ``point``), at a speed, not along a path.

        Each tick asks the QP for one tick of the rotation's twist from where
        the hand is measured, and progress is the hand's measured rotation
        since ``T0``. A path fixed at the start (the hand goal at each angle)
        puts every millimetre the perceived axis is off into the goal; through
        the rigid grasp the lever holds the hand on its true arc, the QP chases
        the difference at full speed, and the weakest wrist joint saturates and
        is driven back (eval door 13: the wrist roll at its 2.2 N m from 24 deg
        of turn on, the hand 30 mm behind). A twist does not accumulate the
        error, but through a held lever any velocity the lever cannot follow is
        still fought out between the servos (eval door 2: the wrist roll
        driven backward at 28 deg). So once the hand has turned
        ``turn_refine_from``, the line is re-estimated from the hand's own
        measured motion (the screw axis of ``T0`` to now), which is the true
        axis wherever the grasp holds.

        Ends at ``angle`` (within ``turn_tolerance``), or when the hand has not
        gained ``turn_progress`` in ``turn_stall_s``, or after
        ``turn_timeout_share`` times ``duration``, or (``yield_room`` > 0) where
        a joint is driven against its command toward a limit that near
        (``_back_driven``). Returns the angle made and why it ended short ("").
        """
        cfg, loop = self.cfg, self._loop()
        n0 = np.asarray(axis, float) / np.linalg.norm(axis)
        n, c = n0.copy(), np.asarray(point, float).copy()
        rate = angle / duration
        t0 = self.clock.now()
        turned, best, best_t, why = 0.0, 0.0, t0, ""
        against: dict[str, int] = {}
        # a joint past its bound stays there, no further: brought back at the QP's return speed
        # while the lever holds the hand, it is fought back by the rest of the arm (eval door 168:
        # the wrist pitch held there, the wrist roll driven backward, the turn stalled at 15 deg)
        return_speed, loop.wbc.config.return_speed = loop.wbc.config.return_speed, 0.0
        try:
            while True:
                T_now = loop.sync()
                w_rel = so3_log(T_now[:3, :3] @ T0[:3, :3].T)
                turned = float(w_rel @ n0)
                left = angle - turned
                if left < cfg.turn_tolerance:
                    break
                now = self.clock.now()
                if turned > best + cfg.turn_progress:
                    best, best_t = turned, now
                if now - best_t > cfg.turn_stall_s:
                    why = f"stalled after {now - t0:.1f} s"
                    break
                if now - t0 > cfg.turn_timeout_share * duration:
                    why = f"timed out after {now - t0:.1f} s"
                    break
                if turned >= cfg.turn_refine_from:
                    n, c = _screw_axis(T0, T_now, n0, c)
                t = now - t0
                # a short ramp up, and a slow-down over the last few degrees (turn_gain per s)
                w = n * min(rate * min(1.0, 0.1 + t / cfg.turn_ramp_s), cfg.turn_gain * left)
                res = loop.wbc.step_twist(np.concatenate([np.cross(w, T_now[:3, 3] - c), w]))
                if not res.ok:
                    self.arm.stop()
                    raise PhaseError(f"the QP refused the turn: {res.reason}")
                loop.send(res)
                self._tick()
                self._check_grasp()
                if yield_room > 0 and self._back_driven(res, against, yield_room):
                    why = "a joint was driven back toward its limit"
                    break
        finally:
            loop.wbc.config.return_speed = return_speed
            self.arm.stop()
        return turned, why

    def _latched_why(self) -> str:
        if self.turn_plan < self.cfg.turn_angle - 1e-9:
            return (f"still latched or locked (the lever could be turned only {math.degrees(self.turn_plan):.0f} "
                    f"of {math.degrees(self.cfg.turn_angle):.0f} deg: the rest is out of the arm's reach)")
        return "still latched or locked"

    def _phase_pull(self) -> str:
        return self._swing(self.cfg.open_angle, opening=True)

    def _swing(self, target: float, opening: bool) -> str:
        """Swing the held door to ``target`` rad along its arc, the hinge re-estimated from the panel.

        Each tick the goal is the *measured* hand turned a little further about
        the current hinge estimate: a wrong hinge distance costs a tick's worth
        of error, never an accumulated one, and the door's own arc corrects it.
        """
        cfg, d, loop = self.cfg, self.door, self._loop()
        meter = DoorAngleMeter(d)
        sign = 1.0 if opening else -1.0
        # what the held hand's turn is measured from: where this swing starts when opening,
        # the hand's pose on the closed door when closing
        T_ref = loop.sync() if opening else self.T_grasp_closed
        t0 = self.clock.now()
        last_read, best, best_t = -1.0, None, t0
        checks = 0  # times the panel has not confirmed the hand's "there"
        cut = None  # the target, where the arm's reach has cut it short
        extended = False  # the lever let back further once the pull ended short (see ``extend``)
        angle = self._read_door(meter)
        tugged = not opening
        unturned = not opening
        if opening:
            self.unturned_by = 0.0
        if opening:
            self._bound_body_joints(target + 0.05)
        reach = self._posture_for_arc(target - angle)
        speed0 = loop.wbc.config.max_linear_speed
        loop.wbc.config.max_linear_speed = max(speed0, cfg.pull_speed * self.hinge_radius)

        def held_now() -> float:
            # what the held hand says: its turn about the hinge since T_ref (the door closed,
            # once the lever is back; where the swing started, before)
            return d.opening_angle(T_ref[:3, :3], loop.sync()[:3, :3])

        def read() -> float:
            # the held hand is a second sensor only while opening: the close may hold the handle in
            # another grip than the one its reference was taken with (eval door 37: 46 deg off)
            return self._read_held(meter, held_now()) if opening else self._read_door(meter, held_now())

        def extends(angle: float) -> bool:
            # the pull ended short of its target (the one the arm's reach cut short, if it did) and
            # of open enough, the lever not yet let back to rest but for a few degrees. Not where it
            # is open enough: pulled on from 22 deg, door 29's wrist yaw went 5 mrad past its limit
            return (opening and unturned and not extended and angle < min(cut or target, cfg.open_enough) - 0.01
                    and self.turned - self.unturned_by > cfg.unturn_final_leave + 0.02)

        def extend(angle: float, goal: float) -> tuple[float, float, np.ndarray]:
            # the lever let back to rest but for a few degrees leaves the wrist more of the arc (eval
            # doors 150 and 169 stopped at 19.7 and 19.8 deg with it 10 deg short of rest). Pulled to
            # the new end of the reach, not on to a stall at its edge: there the held door back-drove
            # door 86's wrist yaw 6 mrad past its limit
            self._unturn(angle, leave=cfg.unturn_final_leave)
            angle = read()
            reach = self._posture_for_arc(goal - angle)
            return angle, reach, d.swing(-angle, self.hinge_radius) @ loop.sync()

        while True:
            now = self.clock.now()
            T_now = loop.sync()
            held = d.opening_angle(T_ref[:3, :3], T_now[:3, :3])
            if now - last_read >= cfg.meter_period_s:
                last_read = now
                r = meter.read(self._frame(cfg.meter_resolution), expect=held)
                # a panel the turned camera barely sees reads wrong (eval door 73, from 19 deg on: 15.5
                # then 22.2 deg with the hand at 21.5 and 22.7, on 270 and 147 points against 3000 and
                # more, the hinge then 1.52 and 1.12 m away for 0.90): take its angle only where the
                # hand agrees, and its hinge distance not at all
                seen = r.ok and r.inliers >= cfg.meter_trust_inliers
                if r.ok and (seen or not opening or abs(r.angle - held) <= cfg.meter_doubt):
                    self._log_door(r.angle)
                    angle = r.angle
                    if seen and r.hinge_radius is not None and 0.4 < r.hinge_radius < 1.4:
                        self.hinge_radius = r.hinge_radius
                    self.door_angle = angle
            progress = sign * held
            if best is None or progress > best + 0.005:
                best, best_t = progress, now
            if not tugged and held * self.hinge_radius > cfg.tug_distance:
                tugged = True
                self.arm.stop()
                angle = read()
                if angle < cfg.tug_min_angle:
                    raise PhaseError(f"the door did not move after a {100 * cfg.tug_distance:.0f} cm tug "
                                      f"(panel at {math.degrees(angle):.1f} deg): {self._latched_why()}",
                                      retry=True)
            if opening and tugged and not unturned and max(angle, held) >= cfg.unturn_after:
                # well past the latch's re-engage zone: let the lever back to rest for the wrist's sake
                unturned = True
                self.arm.stop()
                angle = read()
                self._unturn(angle)
                # read the door again: a door the unturn let swing back (eval door 27: 4.1 to 0.0 deg)
                # would otherwise put the arc's start, and what the hand says, off by that much
                angle = read()
                self._bound_body_joints(target + 0.05)  # with the hinge distance the swing has shown
                reach = self._posture_for_arc(target - angle)
                T_ref = d.swing(-angle, self.hinge_radius) @ loop.sync()  # the unturned hand, door closed
                best, best_t = None, self.clock.now()
                if reach < target - angle - 1e-3:
                    # the arm runs out of reach before the door gets there: pull to the end of the reach
                    target, cut = angle + reach, target
            done = (max(angle, held) >= target - 0.005) if opening else (angle <= target + 0.01 and held <= 0.01)
            if done:
                self.arm.stop()
                # hold on until the door is still: a door let go while it swings coasts on, into the
                # arm or shut (the stopped hand absorbs its momentum through the grasp)
                self.clock.sleep(cfg.settle_s)
                angle = read()
                if opening and angle < target - cfg.pull_confirm_tol and checks < cfg.pull_confirms:
                    # the hand said the door was there, the panel says it is not: what the hand's turn
                    # is measured from was off (eval door 29: the hand said 22.5 deg, the panel 20.0,
                    # the hinge 20.0). Measure it from the panel from here on, and pull on
                    checks += 1
                    T_ref = d.swing(-angle, self.hinge_radius) @ loop.sync()
                    best, best_t = None, self.clock.now()
                    continue
                if extends(angle):
                    angle, reach, T_ref = extend(angle, cut or target)
                    extended, best, best_t, t0 = True, None, self.clock.now(), self.clock.now()
                    if reach > 0.005:
                        target, checks = angle + min(reach, (cut or target) - angle), 0
                        continue
                break
            if now - best_t > cfg.pull_stall_s or now - t0 > cfg.pull_timeout_s:
                self.arm.stop()
                angle = read()
                if extends(angle):
                    angle, reach, T_ref = extend(angle, cut or target)
                    extended, best, best_t, t0 = True, None, self.clock.now(), self.clock.now()
                    if reach > 0.005:
                        target = angle + min(reach, (cut or target) - angle)
                        continue
                if opening and angle >= cfg.open_enough - 0.02:  # as the end of the reach is judged below
                    break
                if not opening and angle <= 0.03:
                    break
                loop.wbc.config.max_linear_speed = speed0
                if not tugged and angle < cfg.tug_min_angle:
                    raise PhaseError(f"the door did not move under a pull (panel at {math.degrees(angle):.1f} deg): "
                                     f"{self._latched_why()}", retry=True)
                if not tugged:  # a door that moved is not latched: the hand did not keep up with it
                    raise PhaseError(f"the door moved to {math.degrees(angle):.1f} deg, then stopped before the "
                                     f"hand had pulled it {100 * cfg.tug_distance:.0f} cm", retry=True)
                raise PhaseError(f"the door stopped at {math.degrees(angle):.1f} deg "
                                  f"({'stalled' if now - best_t > cfg.pull_stall_s else 'timed out'}), "
                                  f"target {math.degrees(target):.0f} deg")
            lead = sign * min(cfg.pull_lead, cfg.pull_speed * 0.25)
            if not opening:
                lead = -min(cfg.pull_lead, max(held, 0.004))
            T_goal = d.swing(lead, self.hinge_radius) @ T_now
            res = loop.wbc.step_pose(T_goal, limit_speed=True)
            if not res.ok:
                self.arm.stop()
                raise PhaseError(f"the QP refused the swing: {res.reason}")
            loop.send(res)
            self._tick()
            self._check_grasp()
        self.door_angle = angle
        loop.wbc.config.max_linear_speed = speed0
        loop.wbc.set_posture_weight(loop.wbc.config.posture_weight)
        if opening and angle < cfg.open_enough - 0.02:
            raise PhaseError(f"the arm can follow the door only to {math.degrees(angle):.1f} deg "
                             f"(needs {math.degrees(cfg.open_enough):.0f}): the rest of the arc is out of reach")
        lever = (f", lever let back {math.degrees(self.unturned_by):.0f} of {math.degrees(self.turned):.0f} deg"
                 if opening else "")
        return (f"door at {math.degrees(angle):.1f} deg (panel), hand says {math.degrees(held):.1f}, "
                f"hinge {self.hinge_radius:.2f} m from the handle{lever}")

    def _posture_toward(self, T_goal: np.ndarray) -> None:
        """Let the IK's configuration for ``T_goal`` draw the QP (see ``set_posture_weight``)."""
        loop = self._loop()
        self.ik.set(self._arm_q())
        self.ik.reach(loop.wbc.arm.tip_frame, self.arm.joint_names, T_goal, rot_weight=1.0, iterations=200)
        loop.wbc.reset_posture(self.ik.positions(self.arm.joint_names))
        loop.wbc.set_posture_weight(self.cfg.arc_posture_weight)

    def _posture_for_arc(self, delta: float) -> float:
        """Plan (IK) the held hand swung by up to ``delta`` more; that configuration draws the QP.

        The walk goes in steps of 0.05 rad; a step that misses by more than 4 mm
        or 3 deg is halved, twice, before the walk stops (the edge of the reach
        lies within it). Returns how much of ``delta`` it reaches: what the arm
        can follow of the arc.
        """
        loop = self._loop()
        T_now = loop.sync()
        now = self._arm_q()
        tip = loop.wbc.arm.tip_frame
        joints = self.arm.joint_names
        steps = max(1, math.ceil(abs(delta) / 0.05))
        best, q_ref = -1.0, now
        # walk the arc from where the arm is; if that stalls short, from the plan's end-of-arc
        # configuration too (the walk from a wrist that the lever's turn left at an odd angle can
        # stall in a local minimum the planned configuration is clear of)
        for seed in [now, *self.q_plan[-1:]]:
            self.ik.set(seed)
            q, done, step = now, 0.0, delta / steps
            while abs(done) < abs(delta) - 1e-9 and abs(step) > abs(delta) / steps / 4 - 1e-12:
                q_last = self.ik.positions(joints)
                T = self.door.swing(done + step, self.hinge_radius) @ T_now
                self.ik.reach(tip, joints, T, rot_weight=1.0, iterations=100)
                pe, oe = pose_error(self.ik.T_base(tip), T)
                if pe <= 0.004 and oe <= math.radians(3):
                    done, q = done + step, self.ik.positions(joints)
                else:
                    self.ik.set(q_last)
                    step /= 2
            if abs(done) > best + 1e-6:
                best, q_ref = abs(done), q
            if abs(done) >= abs(delta) - 1e-9:
                break
        loop.wbc.reset_posture(q_ref)
        loop.wbc.set_posture_weight(self.cfg.arc_posture_weight)
        return best

    def _straight_off(self, offsets: list[np.ndarray], what: str, step: float = 0.03) -> None:
        """Move the hand by the first offset it can make (at least half of), along a straight line.

        The line is walked in ``step`` waypoints, not left to one point-to-point
        QP move: at the edge of the arm's reach that move wanders, and on eval
        door 37 a finger it swung into the open panel knocked the door 4 deg
        shut. The walk ends at the first waypoint the hand cannot reach, and
        where the arm or the fingers would come nearer the panel than the
        margin (or than they start, if they start nearer).
        """
        loop = self._loop()
        last = ""
        for off in offsets:
            T0 = loop.sync()
            dist = float(np.linalg.norm(off))
            floor = self._panel_floor(self._panel_gaps(self._arm_q()))

            def guard(floor: np.ndarray = floor) -> str | None:
                near = np.any(self._panel_gaps(self._arm_q()) < floor)
                return "the arm would come nearer the open panel" if near else None

            n = max(1, math.ceil(dist / step))
            # the open hand may turn on the way (a wrist the pull left at its limits could not
            # back off otherwise); the panel guard watches where the fingers go
            loop.wbc.set_orientation_weight(self.cfg.retreat_orientation_weight)
            try:
                for k in range(1, n + 1):
                    goal = T0.copy()
                    goal[:3, 3] += off * (k / n)
                    rep = loop.move_to(goal, timeout=1.0, tol_pos=0.01, tol_rot=math.pi, guard=guard)
                    self._tick()
                    if not rep.ok:
                        last = rep.reason or rep.outcome
                        break
                else:
                    return
            finally:
                loop.wbc.set_orientation_weight()
            made = float((loop.sync()[:3, 3] - T0[:3, 3]) @ off) / max(dist, 1e-9)
            if made >= 0.5 * dist:
                return
        raise PhaseError(f"{what}: {last}")

    def _arm_q(self) -> dict[str, float]:
        st = self.arm.state()
        return dict(zip(st.names, st.position, strict=True))

    def _unturn(self, door_angle: float, leave: float | None = None) -> None:
        """The latch is clear: let the lever back toward rest, so the wrist has its range for the pull.

        It goes back as far as ``_unturn_reach`` finds room for, and stops early
        where a joint is driven against its command (``_back_driven``): the
        pull then starts with the lever partly turned, which costs reach, not
        safety. ``leave``: how far short of rest the lever stays (``unturn_short``
        by default); a second call lets it back further from where the first
        left it.
        """
        d = self.door
        S = d.swing(door_angle, self.hinge_radius)
        axis_n, axis_p = S[:3, :3] @ d.normal, S[:3, :3] @ d.axis_point + S[:3, 3]
        T0 = self._loop().sync()
        before = self.unturned_by
        leave = self.cfg.unturn_short if leave is None else leave
        want = -d.turn_sign() * max(0.0, self.turned - before - leave)
        back, q_end = self._unturn_reach(axis_n, axis_p, want, T0)
        if abs(back) < 1e-6:
            return
        # the posture that draws the QP is the arc's end for the turned hand: toward the walk's last
        # configuration instead, or it drags the wrist to the far end of its range on the way back
        loop = self._loop()
        loop.wbc.reset_posture(q_end)
        loop.wbc.set_posture_weight(self.cfg.arc_posture_weight)
        made, _ = self._rotate_held(axis_n * math.copysign(1.0, back), axis_p, abs(back), T0,
                                    self.cfg.turn_time_s * 0.6 * abs(back) / max(abs(want), 1e-9),
                                    yield_room=self.cfg.backdrive_room)
        self.unturned_by = before + max(0.0, made)

    def _unturn_reach(self, axis_n: np.ndarray, axis_p: np.ndarray, want: float, T0: np.ndarray
                      ) -> tuple[float, dict[str, float]]:
        """How much of the unturn ``want`` (rad) the arm makes with every joint ``unturn_joint_room`` clear.

        The IK walks the lever back in 5 deg steps from the arm's configuration,
        so it stays on the branch the QP starts on; a step that needs a joint
        nearer its limit than the room ends the walk. A held lever leaves the
        wrist no slack: a joint the walk took to its limit, the QP would hold
        there against the lever and the door. Returns the angle made, with its
        configuration (the QP's posture for the way back).
        """
        ik, joints = self.ik, self.arm.joint_names
        tip = self._loop().wbc.arm.tip_frame
        q0 = self._arm_q()
        room = self.cfg.unturn_joint_room
        saved = dict(ik.bounds)
        lo_hi = ik.limits(joints)
        for j in joints:  # a joint already inside the room may stay where it is, no further
            lo, hi = lo_hi[j]
            a, b = min(q0[j], lo + room), max(q0[j], hi - room)
            if j in saved:
                a, b = max(a, saved[j][0]), min(b, saved[j][1])
            ik.bounds[j] = (a, max(a, b))
        try:
            ik.set(q0)
            steps = max(1, math.ceil(abs(want) / math.radians(5)))
            done, q_done = 0.0, q0
            for k in range(1, steps + 1):
                a = want * k / steps
                T = rotation_about_line(axis_n, axis_p, a) @ T0
                ik.reach(tip, joints, T, rot_weight=1.0, iterations=100)
                pe, oe = pose_error(ik.T_base(tip), T)
                if pe > 0.004 or oe > math.radians(3):
                    break
                done, q_done = a, ik.positions(joints)
        finally:
            ik.bounds.clear()
            ik.bounds.update(saved)
        return done, q_done

    def _read_door(self, meter: DoorAngleMeter, expect: float | None = None) -> float:
        return self._reading(meter, expect).angle

    def _reading(self, meter: DoorAngleMeter, expect: float | None = None) -> DoorReading:
        for _ in range(3):
            r = meter.read(self._frame(self.cfg.meter_resolution), expect)
            if r.ok:
                self._log_door(r.angle)
                self.door_angle = r.angle
                return r
            self.clock.sleep(0.05)
        raise PhaseError(f"the door panel is out of sight: {r.reason}")

    def _read_held(self, meter: DoorAngleMeter, held: float) -> float:
        """The door's angle where the panel and the held hand (``held``) may disagree.

        The trunk turn that helps the pull turns the camera too: on eval door
        54 it looked at the floor by the end of the pull, and the meter read
        the door frame's edge (-0.9 deg with the hand and the hinge at 23.2),
        then a stray line (41.8); the retract then planned around a panel at
        42 deg. A reading that disagrees is taken again with the camera aimed
        at the panel. A panel seen well wins (eval door 29: the hand said 22.5
        deg, the panel and the hinge 20.0); one still barely seen, on fewer than
        ``meter_trust_inliers`` points, or not seen at all, gives way to the
        hand (which holds the door through the grasp, and whose grip is checked
        every tick).
        """
        cfg = self.cfg
        try:
            r = self._reading(meter, held)
        except PhaseError as e:  # out of sight: as barely seen
            r = DoorReading(False, reason=e.reason)
        if not r.ok or abs(r.angle - held) > cfg.meter_doubt:
            d = self.door
            S = d.swing(held, self.hinge_radius)
            beside = d.axis_point + d.toward_hinge * float(np.mean(meter.config.u_range))
            try:
                self._look_at(S[:3, :3] @ beside + S[:3, 3])
                r = self._reading(meter, held)
            except PhaseError:
                pass
        if not r.ok or (abs(r.angle - held) > cfg.meter_doubt and r.inliers < cfg.meter_trust_inliers):
            seen = (f"barely seen ({r.inliers} points), read {math.degrees(r.angle):.1f} deg" if r.ok
                    else f"out of sight ({r.reason})")
            self._event(self.phase, "note", f"the panel {seen}; the held hand's {math.degrees(held):.1f} deg is taken")
            self.door_angle = held
            return held
        return r.angle

    def _phase_release(self) -> str:
        # only to the pre-shape: fully open, straight fingers would sweep into the panel behind the grip
        self._open_hand(self.grip_spec.preshape_aperture)
        self.clock.sleep(self.cfg.release_wait_s)
        self._tick()
        if self.hand.aperture() < 0.9 * self.grip_spec.preshape_aperture:
            raise PhaseError(f"the hand did not open (aperture {self.hand.aperture():.2f})")
        return f"hand open at {self.hand.aperture():.2f}"

    def _phase_retract(self) -> str:
        self._back_off()
        self._to_rest()  # at the pre-shape still: straight fingers would reach further toward the panel
        hand = ""
        opens = True
        if self.fist:
            # it went to rest as a fist; it opens only where its open fingers keep clear of the panel
            opens = bool(np.all(self._panel_gaps(self._arm_q(), fist=False) >= self.cfg.finger_panel_margin))
            self.off_grip = False
            hand = " (the hand went as a fist" + (
                ")" if opens else ", and stays closed: open, it would touch the panel)")
        if opens:
            self._open_hand(self.cfg.release_aperture)
        self._tick()
        if self.phase == "retract":
            # the hand is clear: the door must still be where the pull left it. Look at the panel
            # beside the handle where the pull left it (the trunk that turned with the pull turned
            # the camera too, and at rest it may see only the floor)
            d = self.door
            settled = self.door_angle or 0.0
            S = d.swing(settled, self.hinge_radius)
            beside = d.axis_point + d.toward_hinge * float(np.mean(DoorMeterConfig().u_range))
            try:
                self._look_at(S[:3, :3] @ beside + S[:3, 3])
                r = self._reading(DoorAngleMeter(self.door), expect=self.door_angle)
                if r.inliers < self.cfg.meter_trust_inliers:
                    # eval door 73: 0.5 deg on a panel at 24.7, the view at rest mostly of the floor
                    raise PhaseError(f"the panel is barely in view, {r.inliers} points")
                angle = r.angle
            except PhaseError as e:  # the arm at rest may hide the panel: say so, keep the settled angle
                self.door_angle = settled
                return (f"arm at rest{hand}; the door was not re-measured ({e.reason}); "
                        f"it was let go, still, at {math.degrees(settled):.1f} deg")
            if angle < self.cfg.open_enough - 0.02:
                raise PhaseError(f"after the retract the door is at {math.degrees(angle):.1f} deg: "
                                 f"the arm pushed it back")
            self.door_angle = angle
            return f"arm at rest{hand}; door still at {math.degrees(angle):.1f} deg"
        return f"arm at rest{hand}"

    def _panel_gaps(self, q: dict[str, float], links: tuple[str, ...] | None = None,
                    angle: float | None = None, fist: bool | None = None,
                    head: dict[str, float] | None = None) -> np.ndarray:
        """How far in front of the open panel (as perceived: hinge, angle, face) the robot at ``q`` is.

        One distance per item: each link's convex hull (the one the QP uses
        against self-collision; the link frame where there is none) and, by
        default, the arm's links then the hand frame and its pre-shaped fingers
        (they reach several centimetres past it; a fist's box corners once the
        hand has closed, and, on its way to rest, how far the grip lies outside
        its grasp region, see ``_grip_clearance``). Items beside the panel get +inf.
        ``angle`` defaults to the door's, ``fist`` (the hand's shape) to the hand's now,
        ``head`` (its joints) to where the head is.
        """
        d = self.door
        ang = (self.door_angle or 0.0) if angle is None else angle
        fist = (self.fist if fist is None else fist) and self.grip_spec.fist_box is not None
        S = d.swing(ang, self.hinge_radius)
        n, o = S[:3, :3] @ d.normal, S[:3, :3] @ d.axis_point + S[:3, 3]
        hinge = d.hinge_point(self.hinge_radius)
        u = S[:3, :3] @ -d.toward_hinge  # along the panel, hinge -> free edge
        wbc = self._loop().wbc
        self.ik.set({**self._body_posture(), **(self._head_q() if head is None else head), **q})

        def gap(P: np.ndarray) -> float:
            along = (P - hinge) @ u
            g = np.where((along > -0.05) & (along < self.hinge_radius + self.cfg.panel_edge), (P - o) @ n, np.inf)
            return float(np.min(g)) if len(g) else math.inf

        out = []
        for link in (self.arm.spec.self_collision_links if links is None else links):
            T = self.ik.T_base(link)
            hull = wbc.hull_points(link)
            out.append(gap(hull @ T[:3, :3].T + T[:3, 3] if len(hull) else T[None, :3, 3]))
        if links is None:
            T_tip = self.ik.T_base(wbc.arm.tip_frame)
            fingers = self._fist_corners() if fist else np.asarray(self.grip_spec.preshape_points, float).reshape(-1, 3)
            out += [gap(P[None]) for P in (T_tip[:3, 3], *(fingers @ T_tip[:3, :3].T + T_tip[:3, 3]))]
            if self.off_grip:  # a fist closes on the lever it comes over; open fingers catch on it
                out.append(self._grip_clearance(T_tip))
        return np.array(out)

    def _fist_corners(self) -> np.ndarray:
        """The eight corners of the closed hand's ``fist_box``, in the tip frame."""
        lo, hi = (np.asarray(c, float) for c in self.grip_spec.fist_box)
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])

    def _grip_clearance(self, T_tip: np.ndarray) -> float:
        """How far (m, per axis) the perceived grip lies outside the grasp region of the hand at ``T_tip``.

        A closed hand whose region comes over the grip closes on it again: on
        eval door 101 the fist, on its way to rest, took hold of the lever and
        dragged the door 9 deg shut. Negative inside the region.
        """
        d = self.door
        if d is None:
            return math.inf
        S = d.swing(self.door_angle or 0.0, self.hinge_radius)
        g = S[:3, :3] @ d.grip_point(self.grip_fraction) + S[:3, 3]
        p = T_tip[:3, :3].T @ (g - T_tip[:3, 3])
        c = np.asarray(self.grip_spec.grasp_region_center, float)
        half = np.asarray(self.grip_spec.grasp_region_half_extents, float)
        return float(np.max(np.abs(p - c) - half))

    def _open_hand(self, aperture: float) -> None:
        self.hand.set_aperture(aperture)
        self.fist = self.off_grip = False

    def _close_fist(self, wait: bool = False, off_grip: bool = False) -> None:
        """Close the empty hand: its curled fingers (``fist_box``) reach less far than the pre-shape's.

        ``off_grip``: the panel checks also keep the fist off the grip from now on.
        """
        self.hand.set_aperture(0.0)
        self.fist, self.off_grip = True, off_grip
        if wait:
            t_end = self.clock.now() + 1.5
            while self.hand.aperture() > 0.05 and self.clock.now() < t_end:
                self.clock.sleep(0.05)

    def _body_posture(self) -> dict[str, float]:
        """The joints the app never moves (the other arm), where the profile's rest posture holds them."""
        rest = self.robot.profile.postures.get("rest", {})
        return {j: v for j, v in rest.items() if j not in self.arm.joint_names}

    def _bound_body_joints(self, angle: float) -> None:
        """Bound the whole-body joints so the body stays clear of the panel swung to ``angle``.

        A trunk turn that helps the hand along the arc swings the rest of the
        body (the other arm) forward; where that would meet the opening panel,
        the turn is bounded, in the QP and in the IK alike.
        """
        loop = self._loop()
        body = tuple(self.arm.spec.self_collision_against)
        # the head as the IK model holds it at neutral, not where the look posture turned it: with
        # the head's true pose this bound cost 3 of 55 opened doors their pull (measured)
        q = {**self._arm_q(), **{j: 0.0 for j in (self.head.joint_names if self.head else ())}}
        base = self._panel_gaps(q, body, angle)
        # guard the links that are clear of the panel now; one already near it (a hip beside the
        # hinge) would lock the trunk for nothing
        guarded = tuple(link for link, g in zip(body, base, strict=True) if g >= self.cfg.body_panel_margin)
        if not guarded:
            return
        for j in loop.wbc.arm.whole_body_joints:
            lo, hi = loop.wbc.joint_range(j)
            t0 = min(hi, max(lo, q[j]))

            def gap(t: float, j: str = j) -> float:
                return float(np.min(self._panel_gaps({**q, j: t}, guarded, angle)))

            a = b = t0
            while a - 0.05 >= lo and gap(a - 0.05) >= self.cfg.body_panel_margin:
                a -= 0.05
            while b + 0.05 <= hi and gap(b + 0.05) >= self.cfg.body_panel_margin:
                b += 0.05
            if a > lo or b < hi:
                loop.wbc.bound_joint(j, a, b)
                self.ik.bounds[j] = (a, b)

    def _panel_floor(self, g0: np.ndarray, fingers: bool = True) -> np.ndarray:
        """The nearest each item of ``_panel_gaps`` may come to the panel, from its gaps ``g0`` at the start.

        The arm links keep the full margin; the hand and fingers, which rest
        close beside a door opened toward the body, the smaller one; an item
        that starts nearer may come no nearer than it starts (less 5 mm).
        """
        nl = len(self.arm.spec.self_collision_links)
        margin = np.full(len(g0), self.cfg.finger_panel_margin if fingers else 0.0)
        margin[:nl] = self.cfg.panel_margin if fingers else 0.0
        return np.minimum(margin, g0 - 0.005)

    def _path_clear(self, q0: dict[str, float], q1: dict[str, float], samples: int = 12,
                    fingers: bool = True) -> bool:
        """No checked point comes nearer the panel than the margin, or, if it starts nearer, nearer than it starts.

        ``fingers=False`` checks the arm's hulls and the hand frame only, with no
        margin: the last resort when no path keeps the fingers' margin too.
        """
        nl = len(self.arm.spec.self_collision_links)
        n_items = nl + 1 if not fingers else None
        floor = self._panel_floor(self._panel_gaps(q0)[:n_items], fingers)
        # a whole-body joint (the trunk) that moves swings the head and the other arm too: on eval
        # door 105 the trunk turning back to rest brought the head against the panel
        moved = [j for j in self._loop().wbc.arm.whole_body_joints if abs(q1[j] - q0[j]) > 1e-3]
        body = tuple(self.arm.spec.self_collision_against) if moved else ()
        if body:
            g_body = self._panel_gaps(q0, body)
            floor_body = np.minimum(self.cfg.body_panel_margin if fingers else 0.0, g_body - 0.005)
        # the straight joint-space line is not the QP's, which keeps the arm off the body: check it
        # the same way (eval door 3: from where a short back-off left it, the wrist went through
        # the body on its way to rest)
        # (after the panel's, which rules out most candidate lines for less)
        line = [{n: q0[n] + (q1[n] - q0[n]) * k / samples for n in q0} for k in range(1, samples + 1)]
        for q in line:
            if np.any(self._panel_gaps(q)[:n_items] < floor):
                return False
            if body and np.any(self._panel_gaps(q, body) < floor_body):
                return False
        loop, head = self._loop(), self._head_q()
        try:
            sc_floor = min(self.cfg.self_collision_gap, loop.wbc.self_collision_gap(q0, head) - 0.002)
            return all(loop.wbc.self_collision_gap(q, head) >= sc_floor for q in line)
        finally:
            loop.sync()

    def _head_q(self) -> dict[str, float]:
        if self.head is None:
            return {}
        hs = self.head.state()
        return dict(zip(hs.names, hs.position, strict=True))

    def _to_rest(self) -> None:
        """Back to rest without sweeping through the open panel.

        The joint-space move to rest is checked against the perceived panel,
        straight or through one of the configurations the app knows to be
        good (the profile's ready postures, the plan's). Where the pre-shaped
        fingers would sweep the panel on every way, the hand closes to a fist
        first (its curled fingers reach less far). If every way would
        still cross it, the hand first goes straight down, then straight away
        from the panel, and the check is repeated from there.
        """
        rest = self._posture("rest")
        tip = self._loop().wbc.arm.tip_frame
        route = [rest]
        for leg in range(3):
            found = self._route(self._arm_q(), rest)
            if found is None and not self.fist and self.grip_spec.fist_box is not None \
                    and self._grip_clearance(self._loop().sync()) >= 0.05:
                # the pre-shaped fingers would sweep the panel: the fist reaches less far
                self._close_fist(wait=True, off_grip=True)
                found = self._route(self._arm_q(), rest)
            if found is not None:
                route = found
                break
            T = self._loop().sync()
            n = self.door.swing(self.door_angle or 0.0, self.hinge_radius)[:3, :3] @ self.door.normal
            self.ik.set(rest)
            p_rest = self.ik.T_base(tip)[:3, 3]
            if leg == 0:
                off = np.array([0.0, 0.0, min(0.0, p_rest[2] + self.cfg.rest_approach_height - T[2, 3])])
            else:
                off = n * 0.10
            try:
                self._straight_off([off, 0.5 * off], "clearing the panel")
            except PhaseError:
                pass
        else:
            found = self._route(self._arm_q(), rest, fingers=False)
            if found is None and self._head_level():
                found = self._route(self._arm_q(), rest, fingers=False)
            if found is None:
                raise PhaseError("no way back to rest that clears the open door; the arm holds here")
            route = found
        for q_to in route:
            if not drive_to(self.arm, self.clock, q_to, timeout=self.cfg.rest_timeout_s,
                            tolerance=self.cfg.rest_tolerance, straight=True):
                raise PhaseError("the arm did not get back to rest")

    def _head_level(self) -> bool:
        """Level the head (as at rest) where that keeps it clear of the panel; whether it moved.

        The trunk turning back to rest carries the head along: turned down
        toward the door, it came within 1.4 cm of the open panel on eval door
        156, and no way back to rest was clear of it.
        """
        if self.head is None or self.door_angle is None:
            return False
        rest = self.robot.profile.postures.get("rest", {})
        level = {j: rest.get(j, 0.0) for j in self.head.joint_names}
        now = self._head_q()
        if max(abs(level[j] - now[j]) for j in level) < self.cfg.head_tolerance:
            return False
        body, arm = tuple(self.arm.spec.self_collision_against), self._arm_q()
        floor = np.minimum(self.cfg.body_panel_margin, self._panel_gaps(arm, body) - 0.005)
        for k in range(1, 7):
            head = {j: now[j] + (level[j] - now[j]) * k / 6 for j in level}
            if np.any(self._panel_gaps(arm, body, head=head) < floor):
                return False
        try:
            self._head_to(level)
        except PhaseError:
            return False
        return True

    def _route(self, q: dict[str, float], goal: dict[str, float], fingers: bool = True
               ) -> list[dict[str, float]] | None:
        """Joint-space waypoints from ``q`` to ``goal`` clear of the panel (see ``_path_clear``).

        Straight, or via one known configuration; with ``fingers=False`` (the
        last resort), via a random one too.
        """
        if self._path_clear(q, goal, fingers=fingers):
            return [goal]
        vias = [self._posture("ready"), *({**self._posture("ready"), **q} for q in self._seed_postures())]
        for via in [*vias, *reversed(self.q_plan or [])]:
            if self._path_clear(q, via, fingers=fingers) and self._path_clear(via, goal, fingers=fingers):
                return [via, goal]
        return None if fingers else self._random_via(q, goal)

    def _random_via(self, q: dict[str, float], goal: dict[str, float]) -> list[dict[str, float]] | None:
        """Two straight legs through a random configuration near the line from ``q`` to ``goal``.

        Where the pull left the arm in a configuration none of the known ones
        leads out of (eval door 3: the wrist at the elbow yaw's limit, and the
        straight way to rest through the body). Seeded, and bounded in tries.
        """
        cfg = self.cfg
        rng = np.random.default_rng(cfg.via_seed)
        limits = self.ik.limits(list(q))
        for _ in range(cfg.via_tries):
            t = rng.uniform(0.2, 0.8)
            via = {}
            for n in q:
                lo, hi = limits[n]
                v = q[n] + t * (goal[n] - q[n]) + rng.normal(0.0, cfg.via_spread)
                via[n] = float(min(hi - cfg.plan_margin, max(lo + cfg.plan_margin, v)))
            if self._path_clear(q, via, fingers=False) and self._path_clear(via, goal, fingers=False):
                return [via, goal]
        return None

    def _back_off(self) -> None:
        """Hand off the door with kinematics only, in a straight line: away from the panel, or down.

        After a pull the hand is close to the body, where "straight back" may be
        out of reach; dropping below the handle is then the way out (and the way
        to rest).
        """
        n = self.door.normal
        if self.door_angle:
            n = self.door.swing(self.door_angle, self.hinge_radius)[:3, :3] @ n
        T = self._loop().sync()
        palm = -T[:3, 1] * 0.03
        up, c = self.door.up, self.cfg
        try:
            self._straight_off([palm + n * c.retract_back + up * c.retract_up, palm + n * 0.05 - up * 0.10,
                                n * 0.03 - up * 0.14], "backing the hand off the door")
        except PhaseError as e:
            # a wrist the pull left at its limits may stop short of every line, yet with the hand off
            # the lever (eval door 3: 4.8 cm off the grip, at the elbow yaw's limit); the way to rest
            # is then planned from here, checked to keep off the grip as well as the panel
            clear = self._grip_clearance(self._loop().sync())
            if clear < c.back_off_grip_clear:
                raise
            self.off_grip = True
            self._event("retract", "note", f"{e.reason}; the hand is {100 * clear:.1f} cm off the grip, "
                        f"and goes to rest from here")

    # ------------------------------------------------------------ close
    def _open_door(self) -> DoorGeometry:
        """The handle where the swing left it (the door does not move once released)."""
        d = self.door
        T = d.swing(self.door_angle or 0.0, self.hinge_radius) @ d.T_base_handle
        return DoorGeometry(T, d.length, d.standoff, d.up)

    def _phase_close_approach(self) -> str:
        """The handle where the pull left it; a new plan for grasping it there and pushing it shut."""
        if self.closed_door is None:
            self.closed_door = self.door
        # the handle is placed from the closed door every time (a retry must not swing it twice),
        # at the door's angle measured now: a grasp that missed may have nudged the door
        self.door = self.closed_door
        try:
            self._read_door(DoorAngleMeter(self.door))
        except PhaseError:
            pass  # the panel is hidden: the angle the door was let go at stands
        self.door = self._open_door()
        angle = self.door_angle or 0.0
        self.press = None
        try:
            return self._approach_grasp(angle)
        except PhaseError as e:
            if e.retry or not self._can_press():
                raise
            self._event("close_approach", "note", f"{e.reason}: the fist will press the panel shut instead")
            self.arm.stop()
            self.door = self.closed_door
            try:
                return f"{e.reason}; instead {self._approach_press(angle)}"
            except PhaseError as e2:
                raise PhaseError(f"{e.reason}; {e2.reason}") from None

    def _approach_grasp(self, angle: float) -> str:
        plan = self._plan(arc=(-0.5 * angle, -angle), turn=False, back=self.cfg.close_pregrasp_back)
        self._open_hand(self.grip_spec.preshape_aperture)
        T_pre = self._pregrasp_pose(self.door, self.cfg.close_pregrasp_back)
        # the planned pre-grasp configuration, in joint space (an IK from the arm at rest often
        # stalls short of it), by a way that clears the open panel; the panel check swings the
        # closed door by the door's angle itself
        open_door, self.door = self.door, self.closed_door
        try:
            self._drive_clear(self.q_plan[0], "pre-grasp pose on the open door")
        finally:
            self.door = open_door
        self._ik_move(T_pre, "pre-grasp pose on the open door")
        self._ik_move(self._over_pose(self.door), "over the handle of the open door")
        return plan

    def _phase_close_grasp(self) -> str:
        if self.press is not None:
            return "nothing to hold: the fist presses the panel"
        self._ik_move(self._over_pose(self.door), "over the handle of the open door")
        return self._phase_grasp()

    def _phase_push(self) -> str:
        self.door = self.closed_door
        if self.press is None:
            try:
                return self._swing(self.cfg.close_angle, opening=False)
            except PhaseError as e:
                # the held handle's arc left the reach short of shut: let go, press the rest
                if not self._can_press() or (self.door_angle or 0.0) < 0.03:
                    raise
                self._event("push", "note", f"{e.reason}: the hand lets go and the fist presses the rest")
                self._let_go()
                try:
                    self._approach_press(self.door_angle or 0.0)
                except PhaseError as e2:
                    raise PhaseError(f"{e.reason}; {e2.reason}") from None
        return self._press_shut()

    def _can_press(self) -> bool:
        return bool(self.cfg.press_points) and self.grip_spec.fist_box is not None

    def _phase_close_release(self) -> str:
        if self.press is not None:
            return "nothing held"
        return self._phase_release()

    # ------------------------------------------------------------ close by pressing
    def _press_pose(self, angle: float, depth: float) -> np.ndarray:
        """Tip pose with the fist's foremost point ``depth`` m inside the panel swung to ``angle``."""
        R, P, front = self.press
        d = self.closed_door
        return d.swing(angle, self.hinge_radius) @ make_T(R, P + d.normal * (front - depth))

    def _plan_press(self, angle: float) -> str:
        """A panel point and hand orientation from which the fist reaches the open panel and follows it shut.

        Like the grasp plan, each candidate is an IK walk over the whole task:
        off the panel, on it, half way shut, shut. The handle itself is not
        needed, so the point can sit nearer the hinge, where the open panel
        has come less far toward the body.
        """
        cfg, d = self.cfg, self.closed_door
        corners = self._fist_corners()
        tip, joints = self._loop().wbc.arm.tip_frame, self.arm.joint_names
        start = {**self._arm_q(), **self._posture("ready")}
        seeds = [start] + [{**start, **q} for q in self._seed_postures()]
        up = d.door_up()
        best = None
        yaws = tuple(self.yaw_sign * y for y in cfg.press_yaws)
        for (u, h), tilt, yaw, seed in itertools.product(cfg.press_points, cfg.press_tilts, yaws, seeds):
            R = d.grasp_pose(0.0, tilt, np.zeros(3), yaw)[:3, :3]
            P = d.axis_point + d.toward_hinge * u + up * h
            front = float(np.max(corners @ R.T @ -d.normal))  # the fist's reach past the tip, into the door
            self.press = (R, P, front)
            poses = [self._press_pose(angle, -cfg.press_back), self._press_pose(angle, 0.0),
                     self._press_pose(0.5 * angle, cfg.press_depth), self._press_pose(0.0, cfg.press_depth)]
            self.ik.set(seed)
            sols = []
            for T in poses:
                self.ik.reach(tip, joints, T, rot_weight=1.0, iterations=150)
                pe, oe = pose_error(self.ik.T_base(tip), T)
                if pe > 0.004 or oe > math.radians(3):
                    break
                sols.append(self.ik.positions(joints))
            if best is None or len(sols) > len(best[0]):
                best = (sols, (R, P, front), (u, h, tilt, yaw))
            if len(sols) == len(poses):
                break
        sols, self.press, (u, h, tilt, yaw) = best
        if len(sols) < 4:
            self.press = None
            raise PhaseError(f"the fist cannot press the open panel shut either (best: {len(sols)} of 4 poses)")
        self.q_press = sols
        return (f"the fist presses the panel {100 * u:.0f} cm toward the hinge, {100 * abs(h):.0f} cm "
                f"{'below' if h < 0 else 'above'} the handle (tilt {math.degrees(tilt):.0f} deg, "
                f"yaw {math.degrees(yaw):.0f} deg)")

    def _approach_press(self, angle: float) -> str:
        plan = self._plan_press(angle)
        self._close_fist(wait=True)  # nothing of the hand reaches further toward the panel
        self._drive_clear(self.q_press[0], "the fist off the open panel")
        self._ik_move(self._press_pose(angle, -self.cfg.press_back), "the fist off the open panel")
        return plan

    def _drive_clear(self, q_goal: dict[str, float], what: str) -> None:
        """To ``q_goal`` in joint space by a way that keeps the margins from the open panel, if one is found.

        The way is straight, or through one known configuration, or it comes
        at the panel head-on: first to the hand held 10-20 cm further from the
        panel (an IK solution next to ``q_goal``), then straight in.
        """
        n = self.door.swing(self.door_angle or 0.0, self.hinge_radius)[:3, :3] @ self.door.normal
        route = self._route(self._arm_q(), q_goal)
        if route is None and float(np.min(self._panel_gaps(self._arm_q()))) < 0.03:
            # the hand at rest can lie within a few centimetres of a door opened toward the body,
            # so that any way up and forward starts toward the panel: first straight away from it
            for off in (n * 0.06, self.door.up * 0.12, n * 0.06):
                try:
                    self._straight_off([off, 0.5 * off], "away from the open panel")
                except PhaseError:
                    pass
                route = self._route(self._arm_q(), q_goal)
                if route is not None:
                    break
        q_now = self._arm_q()
        if route is None:
            tip = self._loop().wbc.arm.tip_frame
            self.ik.set(q_goal)
            T_goal = self.ik.T_base(tip)
            for back in (0.10, 0.15, 0.20):
                T_far = T_goal.copy()
                T_far[:3, 3] += n * back
                self.ik.set(q_goal)
                self.ik.reach(tip, self.arm.joint_names, T_far, rot_weight=1.0, iterations=150)
                pe, oe = pose_error(self.ik.T_base(tip), T_far)
                if pe > 0.01 or oe > math.radians(5):
                    continue
                q_far = self.ik.positions(self.arm.joint_names)
                to_far = self._route(q_now, q_far) if self._path_clear(q_far, q_goal) else None
                if to_far is not None:
                    route = [*to_far, q_goal]
                    break
        if route is None:
            return  # no way keeps the margins: the IK's own way follows, guarded (see _ik_move)
        for q in route:
            drive_to(self.arm, self.clock, q, timeout=5.0, tolerance=0.02, straight=True)
            self._tick()

    def _press_shut(self) -> str:
        """The fist onto the panel, then along its arc until the door is shut (the bolt snaps in by itself).

        The path runs only while the fist keeps up with it, so a panel that
        does not give (a door blocked behind) stops the press; it never shoves.
        """
        cfg = self.cfg
        a0 = self.door_angle or 0.0
        T_off, T_on = self._press_pose(a0, -cfg.press_back), self._press_pose(a0, 0.0)

        def onto(s: float, T: float = cfg.press_back / 0.05) -> np.ndarray:
            G = T_on.copy()
            G[:3, 3] = T_off[:3, 3] + (T_on[:3, 3] - T_off[:3, 3]) * min(1.0, s / T)
            return G

        def nothing() -> None:
            return None

        self._follow(onto, cfg.press_back / 0.05, nothing, patient=True)
        duration = max(a0, 0.05) / cfg.press_speed
        stopped = ""
        try:
            self._follow(lambda s: self._press_pose(a0 * (1.0 - min(1.0, s / duration)), cfg.press_depth),
                         duration, nothing, patient=True, keep_up=cfg.press_keep_up, max_lag=cfg.press_max_lag)
        except PhaseError as e:  # the door stopped the fist: shut (on its frame), or blocked
            stopped = e.reason
        self.arm.stop()
        self.clock.sleep(cfg.settle_s)
        angle = self._read_door(DoorAngleMeter(self.closed_door))
        if angle > 0.03:
            raise PhaseError(f"the door stopped at {math.degrees(angle):.1f} deg under the fist"
                             + (f" ({stopped})" if stopped else ""))
        return f"door at {math.degrees(angle):.1f} deg, pressed shut" + (f" (the fist then held: {stopped})"
                                                                          if stopped else "")

    def _phase_close_retract(self) -> str:
        return self._phase_retract()

    # ------------------------------------------------------------ abort
    def _let_go(self) -> None:
        """Open the hand (to the pre-shape, see release) and lift it off the grip before a retry."""
        self.arm.stop()
        self._open_hand(self.grip_spec.preshape_aperture)
        self.clock.sleep(0.6)
        try:
            self._back_off()
        except PhaseError:
            pass

    def _abort(self, reason: str) -> None:
        """Stop, let go, back away and rest: kinematics only, nothing aimed at a perceived target."""
        self._event("abort", "start", reason)
        self.arm.stop()
        try:
            self._open_hand(self.grip_spec.preshape_aperture)
            self.clock.sleep(0.6)
            if self.door is not None and self.loop is not None:
                try:
                    self._back_off()
                except PhaseError as e:
                    # no clear way off the door: hold still rather than sweep the arm through it
                    self._event("abort", "note", f"{e}; the arm holds where it is")
                    return
            self._open_hand(1.0)
            if self.door is not None:
                self._to_rest()
            else:
                drive_to(self.arm, self.clock, self._posture("rest"), timeout=self.cfg.rest_timeout_s,
                         tolerance=self.cfg.rest_tolerance)
        except (PhaseError, RomeoError) as e:
            self._event("abort", "failed", str(e))
        finally:
            self.arm.stop()

    def _log_tf(self, child: str, T: np.ndarray) -> None:
        events = self.robot.events
        events.log_transform("base_link", child, T, self.clock.now())
        if child == "handle_estimate" and self.door is not None:
            events.log_handle_marker(T, self.door.length, self.clock.now())

    def _log_door(self, angle: float) -> None:
        """The perceived door plane (on the panel at the handle's axis, z its normal), as it swings."""
        if self.door is not None:
            self._log_tf("door_plane", self.door.swing(angle, self.hinge_radius) @ self.door.T_base_handle)


__all__ = ["CLOSE_PHASES", "OPEN_PHASES", "DoorOpeningApp"]
