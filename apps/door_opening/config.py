"""Every number the door app uses, with where it comes from.

The 2017 demo's values are the defaults where geometry says nothing (NOTES 2);
everything else is derived at run time from the perceived handle and door.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from romeo_sdk.errors import RomeoError

DEG = math.pi / 180


@dataclass
class DoorAppConfig:
    arm: str | None = None  # the profile's arm and hand to use (default: the first of each)
    hand: str | None = None
    resolution: str = "vga"  # camera resolution for localization
    meter_resolution: str = "qvga"  # for the door-angle meter while pulling (cheaper renders)
    # 1. look
    head_settle_s: float = 1.5  # bound on waiting for the head to reach the look posture
    head_tolerance: float = 4 * DEG  # 2017: done when the head error is below 4 deg
    # 2. localize
    look_pans: tuple[float, ...] = (0.0, 0.3, -0.3)  # head pans (rad) tried in turn when nothing is found
    localize_frames: int = 4  # consecutive agreeing frames before the handle counts as found
    localize_max_frames: int = 12
    localize_agree_m: float = 0.005  # axis points of consecutive frames within this
    min_confidence: float = 0.5
    # 3-6. approach and grasp (poses in the handle frame, from the perceived geometry)
    grip_fraction: float = 0.72  # where along the lever (axis -> free end) the palm closes
    palm_tilt: float = 45 * DEG  # fingers tilted down from "into the door", about the grip axis (the plan picks)
    palm_yaw: float = 0.0  # about the palm normal (the grip tolerates the gripper's grasp angle)
    # the plan: hand orientations tried by IK over grasp, turn and arc; the one that reaches most wins
    plan_tilts: tuple[float, ...] = (-15 * DEG, 0.0, -30 * DEG, -45 * DEG, 15 * DEG, -60 * DEG, 30 * DEG)
    finger_clearance: float = 0.008  # m the open hand keeps off the door face
    plan_margin: float = 0.03  # rad the plan keeps from every joint limit (room for contact forces)
    plan_yaws: tuple[float, ...] = (5 * DEG, -10 * DEG, 20 * DEG, -25 * DEG, 35 * DEG, -40 * DEG)
    plan_grip_fractions: tuple[float, ...] = (0.72, 0.88, 0.55)  # tried in order, the next only if needed
    plan_finger_depths: tuple[float, ...] = (0.0, 0.024)  # m the grip sits further out along the fingers
    # the hand turned over (yaw ~180 deg about the palm normal) in front of the lever, palm toward the
    # door, fingers curling round the grip from below: a grasp for levers too close to the door for
    # fingers pointing into it (stand-offs under ~4.5 cm, the DoorGym meshes), tried only when no
    # candidate above reaches the whole task; the grip may sit further out from the palm. Empty
    # turns it off (the usual hand only).
    plan_flipped_tilts: tuple[float, ...] = (-105 * DEG, -120 * DEG, -90 * DEG, -135 * DEG)
    plan_flipped_yaws: tuple[float, ...] = (180 * DEG, 165 * DEG, 195 * DEG, 150 * DEG, 210 * DEG)
    plan_flipped_palm_gaps: tuple[float, ...] = (0.01, 0.0)  # m, within the grasp region (1 cm to its edge)
    plan_arc: tuple[float, ...] = (0.15, 0.3, 0.39)  # door angles checked along the pull
    # the profile's postures the plan's IK may also start from (beside "ready"), tried only when
    # no candidate from "ready" reaches the whole task: another IK branch may (absent ones are skipped)
    plan_seed_postures: tuple[str, ...] = ("ready_elbow_out",)
    plan_short_turns: tuple[float, ...] = (42 * DEG, 36 * DEG, 30 * DEG)  # tried when turn_angle is out of reach
    over_height: float = 0.05  # m, the palm above the grip before it closes (2017: ~2.5 cm + margin)
    pregrasp_back: float = 0.10  # m toward the robot from "over the handle"
    pbvs_tolerance_m: float = 0.003
    pbvs_tolerance_rad: float = 2 * DEG
    pbvs_timeout_s: float = 4.0
    grasp_press: float = 0.006  # m past the grasp pose while closing (2017 moved 2 cm toward the door)
    holding_min_aperture: float = 0.08  # a hand that closes below this holds nothing
    grasp_retries: int = 2
    turn_retries: int = 1  # the lever turned again where the door did not move and it had turned short
    # 7. unlatch
    turn_angle: float = 50 * DEG  # handles unlatch at 25-45 deg; most stop at ~60 deg
    turn_time_s: float = 1.5
    turn_ramp_s: float = 0.2  # the turn's speed ramps up over this long
    turn_gain: float = 4.0  # 1/s: the last degrees of the turn slow down as the angle left times this
    turn_tolerance: float = 0.5 * DEG  # the turn ends this near its angle (the hand's measured turn)
    turn_timeout_share: float = 3.0  # the turn stops after this many turn times, however it goes
    turn_progress: float = 1 * DEG  # a turn that gains less than this ...
    turn_stall_s: float = 0.5  # ... in this long has stalled
    turn_refine_from: float = 4 * DEG  # from this much turn on, the axis comes from the held hand's motion
    turn_check_share: float = 0.8  # measured lever turn / commanded turn that counts as turned
    turn_agree: float = 12 * DEG  # perceived and held-hand turn must agree this well to use perception
    # 8. pull
    hinge_radius_guess: float = 0.75  # m, axis to hinge before the door's motion tells (2017: ~0.74)
    tug_distance: float = 0.03  # m along the arc before checking that the door moves
    # the door plane must have turned this much after the tug (and be past the latch's re-engage
    # zone, so the lever may go back to rest)
    tug_min_angle: float = 1.2 * DEG
    unturn_after: float = 4 * DEG  # door angle past which the lever is let back to rest
    # the lever is let back this much short of its rest: the hand's turn reads a few degrees more
    # than the lever's (the grip gives), and a hand that drives the lever into its rest stop fights
    # the grasp (eval door 33: the wrist was thrown back 53 deg and the door shut from 4 deg)
    unturn_short: float = 10 * DEG
    unturn_final_leave: float = 4 * DEG  # short of rest, where the arm's reach ends the pull short
    unturn_joint_room: float = 0.12  # rad every joint keeps from its limit while the lever goes back
    # a joint commanded faster than backdrive_cmd (rad/s) that runs the other way faster than
    # backdrive_speed for backdrive_ticks ticks, toward a limit backdrive_room near, is driven by
    # the held door: the move stops (elsewhere the fight harms no limit)
    backdrive_cmd: float = 0.2
    backdrive_speed: float = 0.1
    backdrive_ticks: int = 8  # 3 stopped the way back as it started, on a servo's transient (eval door 26)
    backdrive_room: float = 0.35  # rad
    open_angle: float = 0.41  # rad to pull to (success needs 0.35)
    open_enough: float = 0.37  # rad; a pull that stalls beyond this is taken as done
    pull_confirm_tol: float = 0.01  # rad: a pull the hand says is done, the panel must confirm this near
    pull_confirms: int = 2  # times the pull goes on where the panel does not
    meter_doubt: float = 0.04  # rad between panel and held hand beyond which the camera is aimed at the panel
    meter_trust_inliers: int = 400  # panel points a reading needs for its hinge distance, or to overrule the hand
    pull_speed: float = 0.22  # rad/s of door rotation asked for
    pull_lead: float = 0.03  # rad the goal leads the measured hand along the arc
    pull_timeout_s: float = 8.0
    arc_posture_weight: float = 1e-2  # how hard the planned end-of-arc configuration draws the QP
    pull_stall_s: float = 1.0  # no door progress for this long ends the pull
    settle_s: float = 0.4  # the door held still this long before it is let go
    meter_period_s: float = 0.25  # door plane measured this often while pulling
    # 9-10. release and retract
    release_aperture: float = 1.0  # once the hand is off the door (it lets go at the pre-shape)
    release_wait_s: float = 0.8
    retract_back: float = 0.10  # m away from the door before going to rest
    retract_up: float = 0.03
    retreat_orientation_weight: float = 0.03  # the QP's orientation weight while the open hand backs off
    back_off_grip_clear: float = 0.03  # m off the grip a hand that backed off short must be, to go to rest
    self_collision_gap: float = 0.005  # m the arm keeps from the body on a joint-space path to rest
    via_tries: int = 40  # random configurations the way to rest may go through, where no known one does
    via_spread: float = 0.5  # rad, their spread about the straight line
    via_seed: int = 0
    rest_tolerance: float = 0.03  # rad per joint
    rest_approach_height: float = 0.10  # m above the rest hand the Cartesian retract ends
    panel_margin: float = 0.02  # m the arm's hulls keep in front of the open panel on its way to rest
    body_panel_margin: float = 0.03  # m the body's hulls keep from the panel at the end of the swing
    panel_edge: float = 0.06  # m from the handle's axis to the door's free edge (handles sit 5-9 cm in)
    finger_panel_margin: float = 0.015  # m for the hand and its fingers (about the panel's perceived error)

    rest_timeout_s: float = 5.0
    # 11. close
    close_angle: float = -0.015  # rad: push a little past closed, onto the frame, so the bolt snaps in
    close_pregrasp_back: float = 0.04  # m; the open door's handle is close to the body
    # 11b. where the open door's handle is out of reach, the closed hand (a fist) presses the
    # panel shut instead: points on the door face as (toward the hinge, up) m from the handle's
    # axis, below the lever and clear of its rose, tried in order with these hand orientations
    press_points: tuple[tuple[float, float], ...] = ((0.10, -0.11), (0.18, -0.11), (0.04, -0.12),
                                                     (0.26, -0.11), (0.14, -0.18), (0.22, -0.18))
    press_tilts: tuple[float, ...] = (0.0, -20 * DEG, 20 * DEG)
    press_yaws: tuple[float, ...] = (0.0, 15 * DEG, -15 * DEG, 30 * DEG, -30 * DEG)
    press_back: float = 0.06  # m off the panel the fist starts from
    press_depth: float = 0.006  # m inside the panel the fist's path lies, so that it pushes
    press_speed: float = 0.15  # rad/s of door rotation asked for
    press_keep_up: float = 0.02  # m: the press path advances only while the fist is this close to it
    press_max_lag: float = 0.04  # m: further behind (a door that does not give), the press stops
    # safety of the whole episode
    move_timeout_s: float = 5.0
    follow_keep_up: float = 0.008  # m: a followed path advances only while the hand is this close to it
    follow_max_lag: float = 0.025  # m: further behind, the move stops
    # the handle localizer's parameters that differ from LocalizerConfig's defaults
    perception: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> DoorAppConfig:
        """The configuration a recording keeps (JSON lists back to the tuples the fields hold)."""
        try:
            data = json.loads(text)
        except ValueError as e:
            raise RomeoError(f"the recorded door-app configuration is not JSON ({e})") from None
        return cls().with_overrides(data)

    def with_overrides(self, values: dict[str, Any]) -> DoorAppConfig:
        """A copy with ``values`` set; ``perception.NAME`` sets a localizer parameter.

        Unknown names are refused, so a typo never silently runs the defaults.
        """
        from romeo_sdk.perception import LocalizerConfig

        known = {f.name: f for f in fields(self)}
        out = DoorAppConfig(**asdict(self))
        perception = dict(out.perception)
        loc_fields = {f.name for f in fields(LocalizerConfig)}
        for key, v in values.items():
            if key == "perception" and isinstance(v, dict):
                items = v.items()
            elif key.startswith("perception."):
                items = [(key.split(".", 1)[1], v)]
            elif key in known:
                setattr(out, key, _like(getattr(out, key), v, key))
                continue
            else:
                raise RomeoError(f"the door app has no parameter '{key}'; it has {', '.join(known)}")
            for name, value in items:
                if name not in loc_fields:
                    raise RomeoError(f"the localizer has no parameter '{name}'; it has {', '.join(sorted(loc_fields))}")
                perception[name] = value
        out.perception = perception
        return out


def _like(default: Any, value: Any, key: str) -> Any:
    """``value`` in the type of the field's default (a JSON list becomes the field's tuple)."""
    if isinstance(default, tuple):
        return tuple(value)
    if isinstance(default, bool) or default is None or isinstance(default, str):
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RomeoError(f"the door app's '{key}' is a number, not {value!r}")
        return float(value) if isinstance(default, float) else int(value)
    return value
