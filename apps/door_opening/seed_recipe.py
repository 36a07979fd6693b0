"""The 2017 recipe, as the baseline ``romeo eval door --mode seed`` runs on the same doors.

Fixed wrist-frame twists held for fixed times (NOTES 2), after the 2017
perception (``SeedLocalizer``, which needs a click on the handle: the
evaluator plays the user and gives it). No geometry, no checks: each step
runs whatever happened before. It shares the episode report with the app so
the two compare phase by phase.
"""

from __future__ import annotations

import math
import time

import numpy as np

from romeo_sdk.control.motion import ArmLoop
from romeo_sdk.control.pbvs import PBVSConfig, servo
from romeo_sdk.control.posture import drive_to
from romeo_sdk.errors import RomeoError
from romeo_sdk.geometry import make_T
from romeo_sdk.perception import make_localizer

from .episode import EpisodeResult, PhaseRecord

DEG = math.pi / 180
LOOK_2017 = {"NeckYaw": -24.3 * DEG, "NeckPitch": 16.2 * DEG, "HeadPitch": -7.6 * DEG, "HeadRoll": 0.0}
OFFSET_2017 = 0.168  # m, hand to handle at the end of PBVS
# (name, [vx vy vz wx wy wz] as totals over the duration, duration s, hand aperture before the move)
MOVES_2017 = [
    ("over", [0, 0, 0, -7 * DEG, 0, 0], 1.0, None),
    ("over", [0, 0.10, -0.025, 0, 0, -5 * DEG], 3.0, 0.70),
    ("grasp", [0.02, 0, 0, 0, 0, 0], 2.0, 0.30),
    ("grasp", [0.01, 0.01, 0, 0, 0, 0], 2.0, 0.15),
    ("grasp", [0, 0, 0, 0, 0, 0], 0.5, 0.0),
    ("unlatch", [0, 0, -0.07, 40 * DEG, 0, 0], 3.0, None),
    ("pull", [-0.10, 0, 0, 0, 15 * DEG, 0], 3.0, None),
]


class SeedRecipe:
    def __init__(self, robot, click: tuple[float, float] | None = None, on_phase=None) -> None:
        self.robot = robot
        self.click = click
        self.on_phase = on_phase

    def run(self, close: bool = False) -> EpisodeResult:
        r, clock = self.robot, self.robot.clock
        arm = next(iter(r.arms.values()))
        res = EpisodeResult(success=False, door_angle_rad=None)
        t_sim0, w_sim0 = clock.now(), time.perf_counter()

        def phase(name, fn):
            if self.on_phase:
                self.on_phase(name, "start", "")
            t0, w0 = clock.now(), time.perf_counter()
            detail = fn() or ""
            res.phases.append(PhaseRecord(name, "ok", clock.now() - t0, time.perf_counter() - w0, detail))
            if self.on_phase:
                self.on_phase(name, "ok", detail)

        try:
            self._steps(phase)
            res.success = True  # the recipe has no checks of its own: the evaluator judges it
        except RomeoError as e:
            res.failure_reason = str(e)
            res.failed_phase = res.phases[-1].name if res.phases else "look"
            arm.stop()
        if close:
            res.close_success = False
        res.sim_time_s = clock.now() - t_sim0
        res.wall_time_s = time.perf_counter() - w_sim0
        return res

    def _steps(self, phase) -> None:
        """The 2017 sequence, each step run (and recorded) by ``phase``."""
        r, clock = self.robot, self.robot.clock
        arm = next(iter(r.arms.values()))
        hand = next(iter(r.grippers.values()))
        head = next(iter(r.heads.values()))
        phase("look", lambda: (head.set_targets({k: v for k, v in LOOK_2017.items() if k in head.joint_names}),
                               clock.sleep(1.5)) and None)
        est = {"T": None}
        phase("localize", lambda: self._localize(est))
        ready = r.profile.postures.get("ready", {})
        phase("approach", lambda: drive_to(arm, clock, {j: ready.get(j, 0.0) for j in arm.joint_names}) and None)
        loop = ArmLoop(r)
        R_hand = loop.sync()[:3, :3]
        T = est["T"]
        goal = make_T(R_hand, T[:3, 3] + T[:3, 2] * OFFSET_2017)
        phase("pbvs", lambda: servo(loop, goal, PBVSConfig(timeout=5.0)).outcome)
        for name, total, dur, ap in MOVES_2017:
            if ap is not None:
                hand.set_aperture(ap)
            twist = np.asarray(total, float) / dur
            phase(name, lambda tw=twist, d=dur: loop.cartesian(tw, d, frame="wrist").outcome)
        hand.set_aperture(0.5)
        clock.sleep(0.5)
        phase("release", lambda: None)
        phase("retract", lambda: drive_to(arm, clock, {j: r.profile.postures.get("rest", {}).get(j, 0.0)
                                                         for j in arm.joint_names}, timeout=5.0) and None)
        hand.set_aperture(1.0)

    def _localize(self, est: dict) -> str:
        """The 2017 localizer, seeded by the operator's click, for up to five frames."""
        cam, clock = next(iter(self.robot.cameras.values())), self.robot.clock
        loc = make_localizer("seed")
        loc.reset(click=self.click)
        for _ in range(5):
            frame = cam.read()
            e = loc.localize(frame)
            clock.sleep(0.05)
            if e.ok:
                est["T"] = frame.T_base_camera @ e.T_camera_handle
                return e.summary()
        raise RomeoError(f"the 2017 localizer found no handle: {e.reason}")
