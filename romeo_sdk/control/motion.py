"""Closed loops on the backend clock: hand moves to a pose, Cartesian moves, PBVS.

Each tick: read the arm's joints, seat the QP's model there, solve, send the
velocities through the safe arm, sleep one tick. Every loop is bounded in
simulated time and says how it ended (reached, unreachable, infeasible, timeout),
with the constraints that were in the way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from romeo_sdk.control.whole_body import ControlError, ControlResult, WholeBodyController
from romeo_sdk.geometry import inv_T, pose_error

if TYPE_CHECKING:
    from romeo_sdk.robot import Robot

Frame = Literal["hand", "wrist", "handle", "door", "base"]


@dataclass
class MoveReport:
    outcome: str  # reached | unreachable | infeasible | timeout | guarded | done
    duration_s: float
    position_error: float  # m, final hand pose vs the request
    orientation_error: float  # rad
    limiting: list[str] = field(default_factory=list)
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.outcome in ("reached", "done")


class ArmLoop:
    """Ties a WholeBodyController to a robot's arm and clock."""

    def __init__(self, robot: Robot, controller: WholeBodyController | None = None, arm: str | None = None,
                 hand_pose: Callable[[], np.ndarray] | None = None) -> None:
        self.robot = robot
        self.arm_name = arm or next(iter(robot.profile.arms))
        self.arm = robot.arm(self.arm_name)
        self.wbc = controller or WholeBodyController(robot.profile, robot.model, self.arm_name)
        self.clock = robot.clock
        self.dt = self.wbc.dt
        # the QP's model is seated where the joints will be once the commands in flight show (0 in a
        # lock-step simulator): a one-tick step computed from a reading that lags by several ticks
        # asks again for motion already commanded, and overshoots by as much
        self.latency = robot.hardware.command_latency
        self.hand_pose = hand_pose  # measured T_base_hand (visual, truth); default: forward kinematics
        self.sync()
        self.wbc.reset_posture()

    def sync(self) -> np.ndarray:
        head = {}
        if self.wbc.head_joints and self.robot.heads:
            st = self.robot.head.state()
            head = dict(zip(st.names, st.position, strict=True))
        q = self.arm.expected_positions(self.latency) if self.latency > 0.0 else self.arm.state().position
        self.wbc.set_state(q, head, held=self.arm.held_velocities())
        return self.wbc.T_base_tip()

    def T_base_hand(self) -> np.ndarray:
        """The hand pose the loops close on: measured if a source is given, else FK."""
        return self.hand_pose() if self.hand_pose is not None else self.sync()

    def send(self, res: ControlResult) -> None:
        """Command one tick's answer (or stop), then sleep one tick of backend time."""
        if res.ok:
            self.arm.command_velocities(res.velocities)
            if res.head_targets and self.robot.heads:  # the gaze task moved the head
                self.robot.head.set_targets(res.head_targets, speed=0.3)
        else:
            self.arm.stop()
        self.clock.sleep(self.dt)

    # ---------------------------------------------------------------- moves
    def move_to(self, T_goal: np.ndarray, timeout: float = 5.0, tol_pos: float = 0.002,
                tol_rot: float = math.radians(1.0), stall_s: float = 0.5,
                guard: Callable[[], str | None] | None = None) -> MoveReport:
        """Hand to ``T_goal`` (base frame) under the QP; stops and reports if it stalls short.

        ``guard`` is asked every tick, before the next command: a reason it
        returns stops the move there (outcome ``guarded``). It lets a caller
        keep the arm off what the QP does not model (an open door's panel).
        """
        t0 = self.clock.now()
        best, best_t = math.inf, t0
        res = None
        while True:
            self.sync()
            T_meas = self.T_base_hand()
            pe, oe = pose_error(T_meas, T_goal)
            now = self.clock.now()
            if pe <= tol_pos and oe <= tol_rot:
                self.arm.stop()
                return MoveReport("reached", now - t0, pe, oe)
            why = guard() if guard is not None else None
            if why:
                self.arm.stop()
                return MoveReport("guarded", now - t0, pe, oe, reason=why)
            if best == math.inf or pe + 0.1 * oe < best - max(1e-5, 0.02 * best):  # progress: 2% of what is left
                best, best_t = pe + 0.1 * oe, now
            if now - best_t > stall_s:
                self.arm.stop()
                lim = res.limiting if res is not None else []
                why = ", ".join(lim) if lim else "the arm is stretched or at a singularity"
                return MoveReport("unreachable", now - t0, pe, oe, lim, f"stopped {1000 * pe:.0f} mm short: {why}")
            if now - t0 > timeout:
                self.arm.stop()
                return MoveReport("timeout", now - t0, pe, oe, res.limiting if res else [])
            # close the loop on the measurement: ask the model's hand to move by the measured error
            T_model = self.wbc.T_base_tip()
            T_cmd = T_model @ inv_T(T_meas) @ T_goal if self.hand_pose is not None else T_goal
            res = self.wbc.step_pose(T_cmd)
            if not res.ok:
                self.arm.stop()
                return MoveReport("infeasible", now - t0, pe, oe, res.limiting, res.reason)
            self.send(res)

    def cartesian(self, twist: np.ndarray, duration: float, frame: Frame = "hand",
                  T_base_frame: np.ndarray | None = None, tol_pos: float = 0.005,
                  tol_rot: float = math.radians(2.0)) -> MoveReport:
        """Hold a twist ``[vx vy vz wx wy wz]`` (m/s, rad/s) for ``duration`` s, open loop.

        ``hand`` and ``wrist`` twists are constant in that moving frame (as 2017's
        were); ``handle``, ``door`` and ``base`` twists are about a fixed frame's
        origin, given as ``T_base_frame`` (not needed for ``base``).
        """
        twist = np.asarray(twist, float)
        if twist.shape != (6,) or not np.all(np.isfinite(twist)) or not (0 < duration < 60):
            raise ControlError("a Cartesian move is a finite 6-vector twist held for 0-60 s")
        T_start = self.sync()
        arm = self.wbc.arm
        if frame in ("hand", "wrist"):
            link = arm.tip_frame if frame == "hand" else arm.wrist_frame
            T_tip_F = inv_T(T_start) @ self.wbc.T_base(link)
        elif frame in ("handle", "door", "base"):
            if frame != "base" and T_base_frame is None:
                raise ControlError(f"a move in the {frame} frame needs T_base_frame")
            F = np.eye(4) if frame == "base" else np.asarray(T_base_frame, float)
        else:
            raise ControlError(f"unknown frame '{frame}': hand, wrist, handle, door or base")

        def goal(t: float) -> np.ndarray:
            D = _twist_exp(twist * t)
            if frame in ("hand", "wrist"):
                return T_start @ T_tip_F @ D @ inv_T(T_tip_F)
            return F @ D @ inv_T(F) @ T_start

        t0 = self.clock.now()
        res = None
        limited: set[str] = set()
        while (t := self.clock.now() - t0) < duration:
            self.sync()
            # ask for where the hand should be one tick ahead; speed caps off so the plan is the plan
            res = self.wbc.step_pose(goal(min(duration, t + self.dt)), limit_speed=False)
            if not res.ok:
                self.arm.stop()
                return MoveReport("infeasible", t, res.position_error, res.orientation_error, res.limiting,
                                  res.reason)
            limited.update(res.limiting)
            self.send(res)
        self.arm.stop()
        T_end = self.sync()
        pe, oe = pose_error(T_end, goal(duration))
        ok = pe <= tol_pos and oe <= tol_rot
        return MoveReport("done" if ok else "unreachable", self.clock.now() - t0, pe, oe, sorted(limited),
                          "" if ok else f"landed {1000 * pe:.1f} mm / {math.degrees(oe):.1f} deg from the request")


def _twist_exp(xi: np.ndarray) -> np.ndarray:
    """SE(3) exponential of a twist [v w]: the screw motion a constant twist produces in unit time."""
    import pinocchio as pin

    return pin.exp6(np.asarray(xi, float)).homogeneous
