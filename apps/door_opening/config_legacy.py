"""Recordings made before the configuration had sections keep it flat: their names in today's."""

from __future__ import annotations

from typing import Any

from romeo_sdk.errors import RomeoError

# the names of the flat configuration that recordings made before the sections keep
FLAT = {
    "resolution": "localize.resolution", "meter_resolution": "meter.resolution", "head_settle_s": "look.settle_s",
    "head_tolerance": "look.tolerance", "look_pans": "look.pans", "localize_frames": "localize.frames",
    "localize_max_frames": "localize.max_frames", "localize_agree_m": "localize.agree_m",
    "min_confidence": "localize.min_confidence", "grip_fraction": "grasp.grip_fraction",
    "palm_tilt": "grasp.palm_tilt", "palm_yaw": "grasp.palm_yaw", "plan_tilts": "plan.tilts",
    "finger_clearance": "plan.finger_clearance", "plan_margin": "plan.margin", "plan_yaws": "plan.yaws",
    "plan_grip_fractions": "plan.grip_fractions", "plan_finger_depths": "plan.finger_depths",
    "plan_flipped_tilts": "plan.flipped_tilts", "plan_flipped_yaws": "plan.flipped_yaws",
    "plan_flipped_palm_gaps": "plan.flipped_palm_gaps", "plan_arc": "plan.arc",
    "plan_seed_postures": "plan.seed_postures", "plan_short_turns": "plan.short_turns",
    "over_height": "approach.over_height", "pregrasp_back": "approach.pregrasp_back",
    "pbvs_tolerance_m": "pbvs.tolerance_m", "pbvs_tolerance_rad": "pbvs.tolerance_rad",
    "pbvs_timeout_s": "pbvs.timeout_s", "grasp_press": "grasp.press",
    "holding_min_aperture": "grasp.holding_min_aperture", "grasp_retries": "grasp.retries",
    "turn_retries": "turn.retries", "turn_angle": "turn.angle", "turn_time_s": "turn.time_s",
    "turn_ramp_s": "turn.ramp_s", "turn_gain": "turn.gain", "turn_tolerance": "turn.tolerance",
    "turn_timeout_share": "turn.timeout_share", "turn_progress": "turn.progress", "turn_stall_s": "turn.stall_s",
    "turn_refine_from": "turn.refine_from", "turn_check_share": "turn.check_share", "turn_agree": "turn.agree",
    "hinge_radius_guess": "pull.hinge_radius_guess", "tug_distance": "pull.tug_distance",
    "tug_min_angle": "pull.tug_min_angle", "unturn_after": "unturn.after", "unturn_short": "unturn.short",
    "unturn_final_leave": "unturn.final_leave", "unturn_joint_room": "unturn.joint_room",
    "backdrive_cmd": "backdrive.cmd", "backdrive_speed": "backdrive.speed", "backdrive_ticks": "backdrive.ticks",
    "backdrive_room": "backdrive.room", "open_angle": "pull.open_angle", "open_enough": "pull.open_enough",
    "pull_confirm_tol": "pull.confirm_tol", "pull_confirms": "pull.confirms", "meter_doubt": "meter.doubt",
    "meter_trust_inliers": "meter.trust_inliers", "pull_speed": "pull.speed", "pull_lead": "pull.lead",
    "pull_timeout_s": "pull.timeout_s", "arc_posture_weight": "plan.arc_posture_weight",
    "pull_stall_s": "pull.stall_s", "settle_s": "pull.settle_s", "meter_period_s": "meter.period_s",
    "release_aperture": "release.aperture", "release_wait_s": "release.wait_s", "retract_back": "retract.back",
    "retract_up": "retract.up", "retreat_orientation_weight": "motion.retreat_orientation_weight",
    "back_off_grip_clear": "retract.grip_clear", "self_collision_gap": "panel.self_collision_gap",
    "via_tries": "retract.via_tries", "via_spread": "retract.via_spread", "via_seed": "retract.via_seed",
    "rest_tolerance": "retract.rest_tolerance", "rest_approach_height": "retract.rest_approach_height",
    "panel_margin": "panel.margin", "body_panel_margin": "panel.body_margin", "panel_edge": "panel.edge",
    "finger_panel_margin": "panel.finger_margin", "rest_timeout_s": "retract.rest_timeout_s",
    "close_angle": "close.angle", "close_pregrasp_back": "close.pregrasp_back", "press_points": "press.points",
    "press_tilts": "press.tilts", "press_yaws": "press.yaws", "press_back": "press.back",
    "press_depth": "press.depth", "press_speed": "press.speed", "press_keep_up": "press.keep_up",
    "press_max_lag": "press.max_lag", "move_timeout_s": "motion.move_timeout_s",
    "follow_keep_up": "motion.follow_keep_up", "follow_max_lag": "motion.follow_max_lag",
    "arm": "arm", "hand": "hand", "perception": "perception",
}




def from_flat(data: dict[str, Any], romeo) -> dict[str, Any]:
    """A flat (pre-section) recorded configuration in today's names, with ROMEO's postures it had then.

    ``romeo`` is ROMEO's configuration today: what the flat one had no name for was as it is now.
    """
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k not in FLAT:
            raise RomeoError(f"the recorded door-app configuration has '{k}', which this version does not know")
        out[FLAT[k]] = v
    out["robot"], out["postures"] = "romeo", romeo.postures
    for s in romeo.section_names():
        for name, value in romeo.section_items(s):
            out.setdefault(f"{s}.{name}", value)
    return out
