"""Every number the door app uses, by phase, and where it comes from.

The values that depend on the robot (its arm's reach, its hand's shape, its
servos) have no default here: they come from the robot's own file,
``robots/<profile>.toml`` (``DoorAppConfig.for_robot``), so a second robot
gets its own numbers rather than ROMEO's. The rest are the task's (what
counts as open, how a latch behaves) and the 2017 demo's where geometry says
nothing (NOTES 2). Every field can be set from the command line,
``romeo door --set pull.speed=0.3`` (``with_overrides``); an unknown name is
refused, never silently ignored.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from romeo_sdk.errors import RomeoError

DEG = math.pi / 180
ROBOTS_DIR = Path(__file__).resolve().parent / "robots"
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
    keep_up: float = 0.02  # m: the press path advances only while the fist is this close to it
    max_lag: float = 0.04  # m: further behind (a door that does not give), the press stops
    iterations: int = 150


SECTIONS = {"look": LookConfig, "localize": LocalizeConfig, "motion": MotionConfig, "plan": PlanConfig,
            "approach": ApproachConfig, "pbvs": PbvsConfig, "grasp": GraspConfig, "turn": TurnConfig,
            "unturn": UnturnConfig, "backdrive": BackdriveConfig, "pull": PullConfig, "meter": MeterConfig,
            "release": ReleaseConfig, "panel": PanelConfig, "retract": RetractConfig, "close": CloseConfig,
            "press": PressConfig}


@dataclass
class DoorAppConfig:
    robot: str = ""  # the robot file the values came from
    arm: str | None = None  # the profile's arm and hand to use (default: the arm on the perceived hinge's side)
    hand: str | None = None
    look: LookConfig = field(default_factory=LookConfig)
    localize: LocalizeConfig = field(default_factory=LocalizeConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    plan: PlanConfig = field(default_factory=PlanConfig)
    approach: ApproachConfig = field(default_factory=ApproachConfig)
    pbvs: PbvsConfig = field(default_factory=PbvsConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    turn: TurnConfig = field(default_factory=TurnConfig)
    unturn: UnturnConfig = field(default_factory=UnturnConfig)
    backdrive: BackdriveConfig = field(default_factory=BackdriveConfig)
    pull: PullConfig = field(default_factory=PullConfig)
    meter: MeterConfig = field(default_factory=MeterConfig)
    release: ReleaseConfig = field(default_factory=ReleaseConfig)
    panel: PanelConfig = field(default_factory=PanelConfig)
    retract: RetractConfig = field(default_factory=RetractConfig)
    close: CloseConfig = field(default_factory=CloseConfig)
    press: PressConfig = field(default_factory=PressConfig)
    # the app's own postures by arm and role (the look at a door, the other IK branch of a reach):
    # arm name -> role -> joint -> rad; the robot's file gives them
    postures: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    # the handle localizer's parameters that differ from LocalizerConfig's defaults
    perception: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------ making one
    @classmethod
    def for_robot(cls, robot: str) -> DoorAppConfig:
        """The configuration for robot ``robot`` (a profile name): its file's values over the defaults."""
        path = ROBOTS_DIR / f"{robot}.toml"
        if not path.is_file():
            have = ", ".join(sorted(p.stem for p in ROBOTS_DIR.glob("*.toml"))) or "none"
            raise RomeoError(f"the door app has no configuration for robot '{robot}' (robots it has: {have}); "
                             f"write {path} from robots/romeo.toml, with this robot's numbers")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise RomeoError(f"{path}: not valid TOML ({e})") from None
        return cls(robot=robot).with_overrides(data, where=str(path)).checked()

    def checked(self) -> DoorAppConfig:
        """``self``, once every value that is the robot's has been given; else what is missing, and where."""
        missing = [f"{s}.{f.name}" for s in SECTIONS for f in fields(getattr(self, s))
                   if getattr(getattr(self, s), f.name) is None]
        if missing:
            raise RomeoError(f"the door app's configuration for robot '{self.robot or '?'}' lacks "
                             f"{', '.join(missing)}: give them in robots/<robot>.toml")
        return self

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> DoorAppConfig:
        """The configuration a recording keeps (JSON lists back to the tuples the fields hold)."""
        try:
            data = json.loads(text)
        except ValueError as e:
            raise RomeoError(f"the recorded door-app configuration is not JSON ({e})") from None
        if not isinstance(data, dict):
            raise RomeoError("the recorded door-app configuration is not a JSON object")
        if "look" not in data:  # recorded before the configuration had sections
            data = _from_flat(data)
        return cls().with_overrides(data, where="the recording").checked()

    def with_overrides(self, values: dict[str, Any], where: str = "") -> DoorAppConfig:
        """A copy with ``values`` set: ``section.name`` (or ``{section: {name: ...}}``) for a phase's
        number, ``perception.NAME`` for the localizer's, ``postures``, ``arm``, ``hand``.

        Unknown names are refused, so a typo never silently runs the defaults.
        """
        out = _copy(self)
        for key, value in _flatten(values):
            out._set(key, value, where)
        return out

    def _set(self, key: str, value: Any, where: str) -> None:
        section, _, name = key.partition(".")
        src = f" (in {where})" if where else ""
        if section == "perception" and name:
            from romeo_sdk.perception import LocalizerConfig

            known = {f.name for f in fields(LocalizerConfig)}
            if name not in known:
                raise RomeoError(f"the localizer has no parameter '{name}'{src}; it has {', '.join(sorted(known))}")
            self.perception = {**self.perception, name: value}
        elif section == "postures":
            self.postures = _postures(value if not name else {name: value}, self.postures, where)
        elif section in SECTIONS and name:
            sub = getattr(self, section)
            known = {f.name: f for f in fields(sub)}
            if name not in known:
                raise RomeoError(f"the door app's '{section}' has no parameter '{name}'{src}; "
                                 f"it has {', '.join(known)}")
            setattr(sub, name, _like(known[name].type, getattr(sub, name), value, key))
        elif key in ("arm", "hand", "robot"):
            setattr(self, key, None if value is None else str(value))
        else:
            names = [*SECTIONS, "perception", "postures", "arm", "hand"]
            raise RomeoError(f"the door app has no parameter '{key}'{src}; give section.name, the sections "
                             f"being {', '.join(names)}")


def _copy(cfg: DoorAppConfig) -> DoorAppConfig:
    return replace(cfg, **{s: replace(getattr(cfg, s)) for s in SECTIONS},
                   postures={a: {r: dict(q) for r, q in roles.items()} for a, roles in cfg.postures.items()},
                   perception=dict(cfg.perception))


def _flatten(values: dict[str, Any], prefix: str = ""):
    """(``section.name``, value) pairs of a nested or dotted mapping; postures and perception stay whole.

    A name ending in ``_deg`` is given in degrees: it sets the field without the suffix, in radians.
    """
    for k, v in values.items():
        key = f"{prefix}{k}"
        if key.endswith("_deg") and "." in key:
            key, v = key[: -len("_deg")], _radians(v, key)
        if isinstance(v, dict) and not prefix and k in SECTIONS:
            yield from _flatten(v, f"{key}.")
        elif isinstance(v, dict) and not prefix and k == "perception":
            for name, value in v.items():
                yield f"perception.{name}", value
        else:
            yield key, v


def _radians(value: Any, key: str) -> Any:
    try:
        if isinstance(value, (list, tuple)):
            return [v * DEG for v in value]
        return value * DEG
    except TypeError:
        raise RomeoError(f"the door app's '{key}' is a number of degrees or a list of them, not {value!r}") from None


def _postures(value: Any, base: dict, where: str) -> dict[str, dict[str, dict[str, float]]]:
    out = {a: {r: dict(q) for r, q in roles.items()} for a, roles in base.items()}
    try:
        for arm, roles in value.items():
            for role, joints in roles.items():
                out.setdefault(str(arm), {})[str(role)] = {str(j): float(q) for j, q in joints.items()}
    except (AttributeError, TypeError, ValueError):
        raise RomeoError(f"the door app's postures{f' (in {where})' if where else ''} map an arm to roles, "
                         "each a table of joint angles in rad") from None
    return out


def _like(annotation: Any, current: Any, value: Any, key: str) -> Any:
    """``value`` in the type the field holds (a JSON or TOML list becomes the field's tuple)."""
    kind = str(annotation)
    if "tuple" in kind:
        if not isinstance(value, (list, tuple)):
            raise RomeoError(f"the door app's '{key}' is a list, not {value!r}")
        return tuple(tuple(v) if isinstance(v, list) else v for v in value)
    if kind.startswith("str"):
        return str(value)
    if "int" in kind or "float" in kind:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RomeoError(f"the door app's '{key}' is a number, not {value!r}")
        return int(value) if kind.startswith("int") else float(value)
    return value


# the names of the flat configuration that recordings made before the sections keep
_FLAT = {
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


def _from_flat(data: dict[str, Any]) -> dict[str, Any]:
    """A flat (pre-section) recorded configuration in today's names, with ROMEO's postures it had then."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k not in _FLAT:
            raise RomeoError(f"the recorded door-app configuration has '{k}', which this version does not know")
        out[_FLAT[k]] = v
    base = DoorAppConfig.for_robot("romeo")
    out["robot"], out["postures"] = "romeo", base.postures
    for s in SECTIONS:  # what the flat configuration had no name for: as it was then, ROMEO's
        for f in fields(getattr(base, s)):
            out.setdefault(f"{s}.{f.name}", getattr(getattr(base, s), f.name))
    return out
