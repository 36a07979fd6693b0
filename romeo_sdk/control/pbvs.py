"""Pose-based visual servoing of the hand to ``handle ∘ offset``, with the QP as its solver.

Eye-to-hand, as in 2017: the head camera sees both the handle (perception) and
the hand (a wrist marker, forward kinematics or simulator truth). The error is
the hand-to-goal pose; the commanded twist is lambda(|e|) * e, with the 2017
adaptive gain lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf: gentle
when far, firm when close, so it converges without a long tail. The twist goes
to the whole-body QP, which keeps every limit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from romeo_sdk.control.motion import ArmLoop, MoveReport
from romeo_sdk.geometry import pose_error, so3_log


@dataclass(frozen=True)
class AdaptiveGain:
    """ViSP's adaptive gain; defaults are the 2017 demo's."""

    at_zero: float = 1.5  # lambda(0)
    at_infinity: float = 0.12  # lambda(inf)
    slope_at_zero: float = 8.0  # lambda'(0)

    def __call__(self, x: float) -> float:
        a = self.at_zero - self.at_infinity
        if a <= 0:
            return self.at_zero
        return a * math.exp(-self.slope_at_zero * x / a) + self.at_infinity


@dataclass
class PBVSConfig:
    gain: AdaptiveGain = AdaptiveGain()
    tol_position: float = 0.001  # m (2017: 1 mm)
    tol_rotation: float = math.radians(3.0)  # rad (2017: 3 deg)
    timeout: float = 5.0  # s of backend time
    max_linear_speed: float = 0.12  # m/s cap on the commanded twist
    max_angular_speed: float = 0.6  # rad/s
    stall_s: float = 1.0  # no progress for this long: report, do not chase


def pbvs_twist(T_base_hand: np.ndarray, T_base_goal: np.ndarray, cfg: PBVSConfig) -> np.ndarray:
    """Base-frame twist [v w] that drives the hand toward the goal."""
    e_p = T_base_goal[:3, 3] - T_base_hand[:3, 3]
    e_r = so3_log(T_base_goal[:3, :3] @ T_base_hand[:3, :3].T)
    lam = cfg.gain(float(np.linalg.norm(np.concatenate([e_p, e_r]))))
    v, w = lam * e_p, lam * e_r
    nv, nw = np.linalg.norm(v), np.linalg.norm(w)
    if nv > cfg.max_linear_speed:
        v *= cfg.max_linear_speed / nv
    if nw > cfg.max_angular_speed:
        w *= cfg.max_angular_speed / nw
    return np.concatenate([v, w])


def servo(loop: ArmLoop, goal: Callable[[], np.ndarray] | np.ndarray, cfg: PBVSConfig | None = None,
          on_tick: Callable[[float, float, float], None] | None = None) -> MoveReport:
    """Servo the hand to ``goal`` (base frame; a callable re-reads it each tick, e.g. from perception).

    The loop closes on ``loop.T_base_hand()`` (the measured hand), and the twist is
    applied to the QP's model hand: with a biased forward kinematics the model
    moves by what the measurement says is missing.
    """
    cfg = cfg or PBVSConfig()
    clock = loop.clock
    t0 = clock.now()
    best, best_t = math.inf, t0
    res = None
    while True:
        T_goal = goal() if callable(goal) else goal
        T_hand = loop.T_base_hand()
        loop.sync()
        pe, oe = pose_error(T_hand, T_goal)
        now = clock.now()
        if on_tick is not None:
            on_tick(now - t0, pe, oe)
        if pe <= cfg.tol_position and oe <= cfg.tol_rotation:
            loop.arm.stop()
            return MoveReport("reached", now - t0, pe, oe)
        if best == math.inf or pe + 0.05 * oe < best - max(1e-5, 0.02 * best):  # progress: 2% of what is left
            best, best_t = pe + 0.05 * oe, now
        if now - best_t > cfg.stall_s:
            loop.arm.stop()
            lim = res.limiting if res is not None else []
            return MoveReport("unreachable", now - t0, pe, oe, lim,
                              f"no progress for {cfg.stall_s:.1f} s, {1000 * pe:.0f} mm short: "
                              f"{', '.join(lim) or 'the arm is stretched or at a singularity'}")
        if now - t0 >= cfg.timeout:
            loop.arm.stop()
            return MoveReport("timeout", now - t0, pe, oe, res.limiting if res else [])
        twist = pbvs_twist(T_hand, T_goal, cfg)
        # the twist is about the measured hand; the model's hand is where FK puts it
        T_model = loop.wbc.T_base_tip()
        R_fix = T_model[:3, :3] @ T_hand[:3, :3].T  # measured -> model orientation
        res = loop.wbc.step_twist(np.concatenate([R_fix @ twist[:3], R_fix @ twist[3:]]))
        if not res.ok:
            loop.arm.stop()
            return MoveReport("infeasible", now - t0, pe, oe, res.limiting, res.reason)
        loop.send(res)


__all__ = ["AdaptiveGain", "PBVSConfig", "pbvs_twist", "servo"]
