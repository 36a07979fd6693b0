"""The door app's configuration sections: one per phase (or per thing the phases share), every number named.

``None`` (``ROBOT``) marks a value the robot's own file gives (``robots/<profile>.toml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEG = math.pi / 180
ROBOT = None  # marks a field whose value the robot's file gives


@dataclass
class LookConfig:
    """look, and every head move: the head to a posture, waited for."""

    tolerance: float = 4 * DEG  # 2017: done when the head error is below 4 deg
    settle_s: float = 1.5  # bound on waiting for the head
    speed: float = 0.3  # fraction of the head's speed
    poll_s: float = 0.05
    pans: tuple[float, ...] = (0.0, 0.3, -0.3)  # head pans (rad) tried in turn when no handle is found


@dataclass
class LocalizeConfig:
    resolution: str = "vga"  # the camera's resolution for localization
    frames: int = 4  # consecutive agreeing frames before the handle counts as found
    max_frames: int = 12
    agree_m: float = 0.005  # axis points of consecutive frames within this
    min_confidence: float = 0.5
    period_s: float = 0.05


@dataclass
class MotionConfig:
    """How the hand is moved while nothing is held, and when an IK solution counts as reaching."""

    reached_m: float = 0.004  # an IK solution this near its goal reaches it ...
    reached_rad: float = 3 * DEG  # ... and this near in orientation
    move_timeout_s: float = 5.0
    move_tol_m: float = 0.003  # a QP move's goal tolerance
    move_tol_rad: float = 2 * DEG
    ik_timeout_s: float = 3.0  # a joint-space move to an IK solution
    ik_iterations: int = 300
    joint_tolerance: float = 0.004  # rad per joint, where a joint-space move ends
    follow_keep_up: float = 0.008  # m: a followed path advances only while the hand is this close to it
    follow_max_lag: float = 0.025  # m: further behind, the move stops
    follow_wait_share: float = 3.0  # a patient path waits at most this many times its duration
    straight_step: float = 0.03  # m between the waypoints of a straight line off the door
    straight_tol_m: float = 0.01
    straight_timeout_s: float = 1.0
    straight_min_share: float = 0.5  # a line made this far is as good as made
    retreat_orientation_weight: float = 0.03  # the QP's orientation weight while the open hand backs off
    guard_open_from: float = 0.05  # rad: a door open this far guards the IK's way against its panel
    guard_slack: float = 0.005  # m a point already inside the panel may go further in
    poll_s: float = 0.05  # how often a wait (for the hand to close) looks again


@dataclass
class PlanConfig:
    """The plan: hand orientations tried by IK over grasp, turn and arc; the one that reaches most wins."""

    tilts: tuple[float, ...] | None = ROBOT  # rad about the grip, from "fingers into the door"
    yaws: tuple[float, ...] | None = ROBOT  # rad about the palm normal (a right hand's; mirrored per arm)
    grip_fractions: tuple[float, ...] | None = ROBOT  # along the lever, tried in order
    finger_depths: tuple[float, ...] | None = ROBOT  # m the grip may sit further out along the fingers
    # the hand turned over in front of the lever, palm toward the door, fingers curling round the grip
    # from below: for levers too close to the door for fingers pointing into it, tried only when no
    # usual candidate reaches the whole task. Empty turns it off
    flipped_tilts: tuple[float, ...] | None = ROBOT
    flipped_yaws: tuple[float, ...] | None = ROBOT
    flipped_palm_gaps: tuple[float, ...] | None = ROBOT  # m the grip may sit further from the palm
    region_share: float = 0.8  # of the grasp region's half extents the grip may be moved within
    arc: tuple[float, ...] = (0.15, 0.3, 0.39)  # door angles checked along the pull
    # the app's postures (``postures``) the IK may also start from, beside the profile's "ready",
    # tried only when no candidate from "ready" reaches the whole task
    seed_postures: tuple[str, ...] = ("ready_elbow_out",)
    short_turns: tuple[float, ...] = (42 * DEG, 36 * DEG, 30 * DEG)  # tried when the full turn is out of reach
    margin: float = 0.03  # rad the plan keeps from every joint limit (room for contact forces)
    finger_clearance: float | None = ROBOT  # m the open hand keeps off the door face
    iterations: int = 150
    error_rad_weight: float = 0.01  # m per rad, ranking equally far candidates by their worst error
    toward_iterations: int = 200  # the IK that draws the QP toward a held hand's goal
    arc_step: float = 0.05  # rad per step of the reach walk along the arc
    arc_halvings: int = 2  # a step that misses is halved this often before the walk stops
    arc_iterations: int = 100
    arc_posture_weight: float = 1e-2  # how hard the planned configuration draws the QP along the arc


@dataclass
class ApproachConfig:
    over_height: float | None = ROBOT  # m, the palm above the grip before it closes (2017: ~2.5 cm + margin)
    pregrasp_back: float | None = ROBOT  # m toward the robot from "over the handle"
    joint_timeout_s: float = 5.0  # to the planned pre-grasp configuration, in joint space
    joint_tolerance: float = 0.02
    pregrasp_tol_m: float = 0.01  # the QP's last few cm, to the pre-grasp pose


@dataclass
class PbvsConfig:
    tolerance_m: float = 0.003
    tolerance_rad: float = 2 * DEG
    timeout_s: float = 4.0
    reperceive_s: float = 0.2  # the handle perceived again this often while servoing
    accept_m: float = 0.01  # a servo that ends this near is good enough for the IK moves after it


@dataclass
class GraspConfig:
    grip_fraction: float | None = ROBOT  # where along the lever (axis -> free end) the palm closes
    palm_tilt: float | None = ROBOT  # the hand's tilt before the plan picks one
    palm_yaw: float = 0.0
    press: float | None = ROBOT  # m past the grasp pose while closing (2017 moved 2 cm toward the door)
    press_clearance: float = 0.004  # m the fingers keep off the door face while pressing
    press_s: float = 0.4
    press_stall: float = 0.001  # m behind the press's path: the grip is held (or the door met); the press ends
    settle_s: float = 0.9  # the hand closing on the grip
    holding_min_aperture: float | None = ROBOT  # a hand that closes below this holds nothing
    retries: int = 2  # grasps retried (open and close together) after a miss or a slip


@dataclass
class TurnConfig:
    """unlatch: the held lever turned at a speed about its axis."""

    angle: float = 50 * DEG  # handles unlatch at 25-45 deg; most stop at ~60 deg
    time_s: float | None = ROBOT
    ramp_s: float = 0.2  # the turn's speed ramps up over this long ...
    ramp_start: float = 0.1  # ... from this share of it
    gain: float = 4.0  # 1/s: the last degrees slow down as the angle left times this
    tolerance: float = 0.5 * DEG  # the turn ends this near its angle (the hand's measured turn)
    timeout_share: float = 3.0  # the turn stops after this many turn times, however it goes
    progress: float = 1 * DEG  # a turn that gains less than this ...
    stall_s: float = 0.5  # ... in this long has stalled
    refine_from: float = 4 * DEG  # from this much turn on, the axis comes from the held hand's motion
    check_share: float = 0.8  # measured lever turn / commanded turn that counts as turned
    agree: float = 12 * DEG  # perceived and held-hand turn must agree this well to use perception
    retries: int = 1  # turned again where the door did not move and the lever had turned short


@dataclass
class UnturnConfig:
    """The lever let back toward rest once the latch is clear, for the wrist's sake."""

    after: float = 4 * DEG  # door angle past which the lever is let back (past the latch's re-engage zone)
    # the lever is let back this much short of its rest: the hand's turn reads a few degrees more
    # than the lever's, and a hand that drives the lever into its rest stop fights the grasp
    short: float = 10 * DEG
    final_leave: float = 4 * DEG  # short of rest, where the arm's reach ends the pull short
    joint_room: float = 0.12  # rad every joint keeps from its limit while the lever goes back
    step: float = 5 * DEG  # the IK walks the lever back in steps of this
    iterations: int = 100
    time_share: float = 0.6  # of the turn's time, for the same angle


@dataclass
class BackdriveConfig:
    """A joint commanded faster than ``cmd`` (rad/s) that runs the other way faster than ``speed`` for
    ``ticks`` ticks, toward a limit ``room`` near, is driven by the held door: the move stops there."""

    cmd: float = 0.2
    speed: float = 0.1
    ticks: int = 8
    room: float = 0.35


@dataclass
class PullConfig:
    open_angle: float = 0.41  # rad to pull to (success needs 0.35)
    open_enough: float = 0.37  # rad; a pull that stalls beyond this is taken as done
    open_slack: float = 0.02  # rad short of open enough still taken as the end of the reach
    hinge_radius_guess: float = 0.75  # m, axis to hinge before the door's motion tells (2017: ~0.74)
    hinge_radius_range: tuple[float, float] = (0.4, 1.4)  # m, a hinge distance the swing may show
    tug_distance: float = 0.03  # m along the arc before checking that the door moves
    tug_min_angle: float = 1.2 * DEG  # the panel must have turned this much after the tug
    speed: float | None = ROBOT  # rad/s of door rotation asked for
    lead: float = 0.03  # rad the goal leads the measured hand along the arc ...
    lead_time: float = 0.25  # ... at most this long of ``speed``
    timeout_s: float = 8.0
    stall_s: float = 1.0  # no door progress for this long ends the pull
    progress: float = 0.005  # rad of the held hand's turn that counts as progress
    there: float = 0.005  # rad short of the target that counts as there
    confirm_tol: float = 0.01  # rad: a pull the hand says is done, the panel must confirm this near
    confirms: int = 2  # times the pull goes on where the panel does not
    settle_s: float = 0.4  # the door held still this long before it is let go
    body_bound_past: float = 0.05  # rad past the target the body is kept clear of the panel for
    reach_left: float = 0.005  # rad of reach below which an extended pull does not go on
    extend_short: float = 0.01  # rad short of the target (or open enough) that lets the lever back further
    extend_room: float = 0.02  # rad the lever must have left beyond ``unturn.final_leave`` to be let back


@dataclass
class MeterConfig:
    """The door's angle from the panel (``door_meter.py``) while and after the pull."""

    resolution: str = "qvga"  # cheaper renders, enough for a line fit
    period_s: float = 0.25  # the panel measured this often while pulling
    doubt: float = 0.04  # rad between panel and held hand beyond which the camera is aimed at the panel
    trust_inliers: int = 400  # panel points a reading needs for its hinge distance, or to overrule the hand
    tries: int = 3
    retry_s: float = 0.05


@dataclass
class ReleaseConfig:
    wait_s: float = 0.8
    open_share: float = 0.9  # of the pre-shape's aperture that counts as open
    aperture: float = 1.0  # once the hand is off the door (it lets go at the pre-shape)


@dataclass
class PanelConfig:
    """How near the robot may come to the open door's panel, as perceived."""

    margin: float | None = ROBOT  # m the arm's hulls keep in front of the open panel on its way to rest
    finger_margin: float | None = ROBOT  # m for the hand and its fingers (about the panel's perceived error)
    body_margin: float | None = ROBOT  # m the body's hulls keep from the panel
    edge: float = 0.06  # m from the handle's axis to the door's free edge (handles sit 5-9 cm in)
    behind_hinge: float = 0.05  # m past the hinge still counted as panel
    slack: float = 0.005  # m a point already nearer may come nearer still
    self_collision_gap: float = 0.005  # m the arm keeps from the body on a joint-space path
    self_collision_slack: float = 0.002
    samples: int = 12  # points checked along a joint-space line
    moved: float = 1e-3  # rad a whole-body joint must move to swing the body with it
    body_step: float = 0.05  # rad of the whole-body bound's search


@dataclass
class RetractConfig:
    back: float = 0.10  # m away from the door before going to rest
    up: float = 0.03
    palm_back: float = 0.03  # m out of the palm, with every back-off line
    # where the first line off the door (palm_back, back, up) cannot be made: (share of palm_back, away, up) m
    down_lines: tuple[tuple[float, float, float], ...] = ((1.0, 0.05, -0.10), (0.0, 0.03, -0.14))
    fallback_share: float = 0.5  # a line off the panel that cannot be made is tried at this share of it
    grip_clear: float = 0.03  # m off the grip a hand that backed off short must be, to go to rest from there
    rest_tolerance: float = 0.03  # rad per joint
    rest_timeout_s: float = 5.0
    rest_approach_height: float = 0.10  # m above the rest hand the Cartesian retract ends
    clear_back: float = 0.10  # m straight away from the panel, where no way to rest clears it
    legs: int = 3  # down, away, and the same again, before the last resort
    fist_grip_clear: float = 0.05  # m off the grip the hand must be to close to a fist
    fist_wait_s: float = 1.5
    fist_closed: float = 0.05  # aperture of a closed fist
    let_go_s: float = 0.6
    via_tries: int = 40  # random configurations the way to rest may go through, where no known one does
    via_spread: float = 0.5  # rad, their spread about the straight line ...
    via_span: tuple[float, float] = (0.2, 0.8)  # ... at a point of it drawn from this span
    via_seed: int = 0
    head_level_steps: int = 6  # points checked along the head's way to level
    way_timeout_s: float = 5.0
    way_tolerance: float = 0.02
    near_panel: float = 0.03  # m: a hand this near the panel first moves straight away from it
    away_lines: tuple[tuple[float, float], ...] = ((0.06, 0.0), (0.0, 0.12), (0.06, 0.0))  # (away, up) m
    come_backs: tuple[float, ...] = (0.10, 0.15, 0.20)  # m further from the panel, to come at it head-on
    come_back_tol_m: float = 0.01
    come_back_tol_rad: float = 5 * DEG
    come_back_iterations: int = 150


@dataclass
class CloseConfig:
    angle: float = -0.015  # rad: push a little past closed, onto the frame, so the bolt snaps in
    pregrasp_back: float | None = ROBOT  # m; the open door's handle is close to the body
    arc: tuple[float, ...] = (0.5, 1.0)  # shares of the open angle checked along the push
    shut: float = 0.03  # rad: a door this near closed is shut (the bolt snaps in)
    there: float = 0.01  # rad (panel) and held-hand turn at which the push is there
    lead_min: float = 0.004  # rad the push's goal leads at least


@dataclass
class PressConfig:
    """Where the open door's handle is out of reach, the closed hand (a fist) presses the panel shut."""

    # points on the door face as (toward the hinge, up) m from the handle's axis, below the lever
    # and clear of its rose, tried in order with these hand orientations
    points: tuple[tuple[float, float], ...] | None = ROBOT
    tilts: tuple[float, ...] | None = ROBOT
    yaws: tuple[float, ...] | None = ROBOT
    back: float = 0.06  # m off the panel the fist starts from
    depth: float = 0.006  # m inside the panel the fist's path lies, so that it pushes
    speed: float = 0.15  # rad/s of door rotation asked for
    onto_speed: float = 0.05  # m/s onto the panel
    min_angle: float = 0.05  # rad: a press at least this long
    ease: float = 0.03  # rad before shut over which the path eases out of the panel to its face
    end_lag: float = 0.0005  # m behind its path in those last ``ease`` rad, the fist has met the shut door
    keep_up: float = 0.02  # m: the press path advances only while the fist is this close to it
    max_lag: float = 0.04  # m: further behind (a door that does not give), the press stops
    iterations: int = 150


SECTIONS = {"look": LookConfig, "localize": LocalizeConfig, "motion": MotionConfig, "plan": PlanConfig,
            "approach": ApproachConfig, "pbvs": PbvsConfig, "grasp": GraspConfig, "turn": TurnConfig,
            "unturn": UnturnConfig, "backdrive": BackdriveConfig, "pull": PullConfig, "meter": MeterConfig,
            "release": ReleaseConfig, "panel": PanelConfig, "retract": RetractConfig, "close": CloseConfig,
            "press": PressConfig}
