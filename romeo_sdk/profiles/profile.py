"""Robot profiles: what a robot is, as data (``<name>.toml`` beside this file).

Code that Pepper would share reads everything robot-specific from here, so a
new robot is a new TOML file, not new code.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from romeo_sdk.errors import ProfileError

PROFILE_DIR = Path(__file__).parent


@dataclass(frozen=True)
class ModelSpec:
    distribution: str
    urdf: str
    base_link: str
    floor_frame: str
    sim_no_collision: tuple[str, ...] = ()
    # joints a fixed-base simulation holds rigid at 0 (the legs): their motors were 40% of a physics step
    sim_frozen: tuple[str, ...] = ()


@dataclass(frozen=True)
class ControlSpec:
    tick: float
    watchdog_timeout: float
    position_margin: float
    velocity_scale: float
    # rad/s^2 the servos brake at, for every joint unless ``accelerations`` names it (0: no braking plan)
    acceleration: float = 0.0
    accelerations: tuple[tuple[str, float], ...] = ()

    def acceleration_of(self, joint: str) -> float:
        return dict(self.accelerations).get(joint, self.acceleration)


@dataclass(frozen=True)
class WholeBodySpec:
    """What the whole-body QP keeps: self-collision distances (the pairs are per arm) and the support polygon."""

    self_collision_margin: float = 0.01  # m kept between an arm's links and what they keep clear of
    self_collision_trigger: float = 0.05  # m at which the constraint starts acting
    support_frames: tuple[str, ...] = ()  # sole frames
    foot_polygon: tuple[tuple[float, float], ...] = ()  # xy corners in each sole frame
    com_margin: float = 0.02  # m inside the support polygon
    gaze_frame: str = ""  # a camera frame whose z axis the gaze task points


@dataclass(frozen=True)
class MarkerSpec:
    """A fiducial on a link (the visual hand pose): an ArUco marker of ``size`` (the black
    square's side, m) at ``xyz``/``rpy`` in ``frame``; its z axis faces out of the surface."""

    name: str
    frame: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    dictionary: str
    id: int
    size: float


@dataclass(frozen=True)
class ArmSpec:
    """A velocity chain and what goes with it.

    ``side`` says which side of the body the arm hangs on: an app that can use
    either arm picks the one on the side a task lies (the door app: the arm on
    the hinge side, so the arc of a door opened toward the robot runs away
    from the body). ``hand`` and ``marker`` name the gripper and the wrist
    marker of this arm; ``postures`` maps a role ("ready", ...) to this
    arm's own posture of that role, since the profile's postures are written
    for one arm (an app's own postures live in the app's configuration). The self-collision lists are
    this arm's links and what they must keep clear of (the body, the other arm).
    """

    name: str
    joints: tuple[str, ...]
    whole_body_joints: tuple[str, ...]
    tip_frame: str
    wrist_frame: str
    side: str = ""  # "left" | "right" | "" (a single, central arm)
    hand: str = ""
    marker: str = ""
    postures: dict[str, str] = field(default_factory=dict)
    self_collision_links: tuple[str, ...] = ()
    self_collision_against: tuple[str, ...] = ()
    # +1 for an arm whose tip frame has the profile's reference handedness, -1 for its mirror image:
    # a turn of the hand about its palm normal reads the other way on a mirrored hand, so an app's
    # hand yaws (written for the reference hand) are multiplied by this
    mirror_sign: float = 1.0

    def posture_name(self, role: str) -> str:
        """This arm's posture for ``role`` (the role's own name when the arm gives none)."""
        return self.postures.get(role, role)


@dataclass(frozen=True)
class GripperSpec:
    name: str
    joint: str
    link: str
    speed: float
    grasp_region_center: tuple[float, float, float]
    grasp_region_half_extents: tuple[float, float, float]
    grasp_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    grasp_max_angle_deg: float = 45.0
    # the hand pre-shaped for a grasp, and points bounding it in the tip frame (kept clear of surfaces)
    preshape_aperture: float = 1.0
    preshape_points: tuple[tuple[float, float, float], ...] = ()
    # the closed hand (a fist), bounded by a box in the tip frame: what presses on a surface
    # when the hand pushes instead of holding (min corner, max corner)
    fist_box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


@dataclass(frozen=True)
class HeadSpec:
    """The head's joints, and which of them do what.

    ``aim_joints`` point the camera (a head roll only turns the image);
    ``gaze_joints`` are the ones the whole-body QP may turn to keep the hand in
    view (the neck's). Both default to all the joints.
    """

    name: str
    joints: tuple[str, ...]
    aim_joints: tuple[str, ...] = ()
    gaze_joints: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for role in ("aim_joints", "gaze_joints"):
            if not getattr(self, role):
                object.__setattr__(self, role, self.joints)


@dataclass(frozen=True)
class CameraSpec:
    name: str
    frame: str
    optical_rpy: tuple[float, float, float]
    width: int
    height: int
    hfov_deg: float
    vfov_deg: float
    min_range: float
    max_range: float
    default_resolution: str
    resolutions: dict[str, tuple[int, int]]
    noise: dict[str, float]

    @property
    def fx(self) -> float:
        return self.width / (2 * math.tan(math.radians(self.hfov_deg) / 2))

    @property
    def fy(self) -> float:
        return self.height / (2 * math.tan(math.radians(self.vfov_deg) / 2))


@dataclass(frozen=True)
class NaoqiSpec:
    """How NAOqi names this robot's parts: ALMotion's chains and ALVideoDevice's camera indexes.

    ``cameras`` maps a NAOqi camera index to the profile camera whose images it
    serves; ``color_camera`` and ``depth_camera`` are the indexes a client reads
    an RGB-D frame from (registered, as the profile camera they name is).
    ``velocity_horizon`` bounds the ``naoqi://`` backend's emulated velocity: a
    joint's moving target stays within ``|v|`` times it of the joint, so a
    client that drops out moves a joint by at most that much.
    """

    chains: dict[str, tuple[str, ...]] = field(default_factory=dict)
    cameras: dict[int, str] = field(default_factory=dict)
    color_camera: int = 0
    depth_camera: int = 2
    velocity_horizon: float = 0.1
    cycle: float = 0.01  # s, the stub's motion cycle (NAOqi's DCM runs at 10-20 ms)
    torso_frame: str = ""  # ALMotion's FRAME_TORSO (the model's base link when empty)
    command_latency: float = 0.03  # s from a setAngles to the getAngles that shows it (see Hardware)


@dataclass(frozen=True)
class RobotProfile:
    name: str
    model: ModelSpec
    control: ControlSpec
    arms: dict[str, ArmSpec]
    grippers: dict[str, GripperSpec]
    heads: dict[str, HeadSpec]
    cameras: dict[str, CameraSpec]
    postures: dict[str, dict[str, float]] = field(default_factory=dict)
    whole_body: WholeBodySpec = field(default_factory=WholeBodySpec)
    markers: dict[str, MarkerSpec] = field(default_factory=dict)
    naoqi: NaoqiSpec = field(default_factory=NaoqiSpec)
    source: str = ""

    def posture(self, name: str, joints: tuple[str, ...]) -> dict[str, float]:
        """The named posture's values for ``joints`` (joints it does not set are left out)."""
        if name not in self.postures:
            raise ProfileError(f"profile '{self.name}' has no posture '{name}'; "
                               f"it has {', '.join(self.postures)}")
        return {j: v for j, v in self.postures[name].items() if j in joints}

    def controlled_joints(self) -> tuple[str, ...]:
        """Every joint a part commands (arms with their whole-body joints, heads, hands)."""
        out: list[str] = []
        for arm in self.arms.values():
            out += [*arm.joints, *arm.whole_body_joints]
        for head in self.heads.values():
            out += head.joints
        out += [g.joint for g in self.grippers.values()]
        return tuple(dict.fromkeys(out))

    def self_collision_pairs(self) -> tuple[tuple[str, str], ...]:
        """Every arm's (moving link, link it must keep clear of) pairs, each once."""
        pairs = [(a, b) for arm in self.arms.values()
                 for a in arm.self_collision_links for b in arm.self_collision_against]
        return tuple(dict.fromkeys(pairs))

    def arm_on(self, side: str) -> ArmSpec:
        """The arm on ``side`` of the body (``left`` or ``right``), or the profile's first."""
        return next((a for a in self.arms.values() if a.side == side), next(iter(self.arms.values())))

    def hand_of(self, arm: str) -> str:
        """The gripper of ``arm``: the one it names, or the profile's first."""
        return self.arms[arm].hand or next(iter(self.grippers))

    def _check_references(self) -> None:
        for arm in self.arms.values():
            where = f"profile '{self.name}': arms.{arm.name}"
            if arm.hand and arm.hand not in self.grippers:
                raise ProfileError(f"{where}.hand names no gripper '{arm.hand}'; it has {', '.join(self.grippers)}")
            if arm.marker and arm.marker not in self.markers:
                raise ProfileError(f"{where}.marker names no marker '{arm.marker}'")
            missing = [v for v in arm.postures.values() if v not in self.postures]
            if missing:
                raise ProfileError(f"{where}.postures names postures the profile lacks: {', '.join(missing)}")


def _req(table: dict[str, Any], key: str, where: str) -> Any:
    if key not in table:
        raise ProfileError(f"profile {where}: missing key '{key}'")
    return table[key]


def _box(value: Any, where: str) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
    """An axis-aligned box as [[min x, y, z], [max x, y, z]], or None when the profile gives none."""
    if value is None:
        return None
    try:
        lo, hi = (tuple(float(c) for c in corner) for corner in value)
    except (TypeError, ValueError):
        raise ProfileError(f"profile {where}: a box is [[min x, y, z], [max x, y, z]]") from None
    if len(lo) != 3 or len(hi) != 3 or any(a > b for a, b in zip(lo, hi, strict=True)):
        raise ProfileError(f"profile {where}: a box is [[min x, y, z], [max x, y, z]], min <= max")
    return lo, hi


def _arm(name: str, a: dict[str, Any], wb: dict[str, Any], source: str) -> ArmSpec:
    """An arm table; its self-collision lists may also sit under [whole_body] (a one-arm profile)."""
    side = str(a.get("side", ""))
    if side not in ("", "left", "right"):
        raise ProfileError(f"profile {source}: arms.{name}.side must be left|right, not {side!r}")
    postures = a.get("postures", {})
    if not isinstance(postures, dict):
        raise ProfileError(f"profile {source}: arms.{name}.postures maps roles to posture names")
    return ArmSpec(
        name, tuple(a["joints"]), tuple(a.get("whole_body_joints", ())), a["tip_frame"], a["wrist_frame"],
        side=side, hand=str(a.get("hand", "")), marker=str(a.get("marker", "")),
        postures={str(k): str(v) for k, v in postures.items()},
        self_collision_links=tuple(a.get("self_collision_links", wb.get("self_collision_links", ()))),
        self_collision_against=tuple(a.get("self_collision_against", wb.get("self_collision_against", ()))),
        mirror_sign=_sign(a.get("mirror_sign", 1.0), f"{source}: arms.{name}.mirror_sign"),
    )


def _sign(value: Any, where: str) -> float:
    if value not in (1, -1):
        raise ProfileError(f"profile {where} is 1 or -1, not {value!r}")
    return float(value)


def _head(name: str, h: dict[str, Any], source: str) -> HeadSpec:
    joints = tuple(h["joints"])
    roles = {r: tuple(h.get(r, ())) for r in ("aim_joints", "gaze_joints")}
    for role, names in roles.items():
        bad = [j for j in names if j not in joints]
        if bad:
            raise ProfileError(f"profile {source}: heads.{name}.{role} names joints the head lacks: {', '.join(bad)}")
    return HeadSpec(name, joints, **roles)


def control_spec(c: dict, source: str) -> ControlSpec:
    """The ``[control]`` table (a dict as TOML gives it) as a ``ControlSpec``, its accelerations checked."""
    acc = c.get("accelerations", {})
    spec = ControlSpec(float(c["tick"]), float(c["watchdog_timeout"]), float(c["position_margin"]),
                       float(c["velocity_scale"]), float(c.get("acceleration", 0.0)),
                       tuple((str(j), float(a)) for j, a in acc.items()))
    for what, a in [("acceleration", spec.acceleration), *((f"accelerations.{j}", a) for j, a in spec.accelerations)]:
        if not (math.isfinite(a) and a >= 0.0):
            raise ProfileError(f"{source}: control.{what} = {a}: expected a braking acceleration >= 0 rad/s^2 "
                               "(0: no braking plan)")
    return spec


def _naoqi(n: dict[str, Any], cameras: dict[str, CameraSpec], source: str) -> NaoqiSpec:
    try:
        idx = {int(k): str(v) for k, v in n.get("cameras", {}).items()}
    except ValueError:
        raise ProfileError(f"profile {source}: naoqi.cameras maps camera indexes (0, 1, 2) to cameras") from None
    bad = [v for v in idx.values() if v not in cameras]
    if bad:
        raise ProfileError(f"profile {source}: naoqi.cameras names cameras the profile lacks: {', '.join(bad)}")
    spec = NaoqiSpec({str(k): tuple(v) for k, v in n.get("chains", {}).items()}, idx,
                     int(n.get("color_camera", 0)), int(n.get("depth_camera", 2)),
                     float(n.get("velocity_horizon", 0.1)), float(n.get("cycle", 0.01)),
                     str(n.get("torso_frame", "")), float(n.get("command_latency", 0.03)))
    if idx and (spec.color_camera not in idx or spec.depth_camera not in idx):
        raise ProfileError(f"profile {source}: naoqi.color_camera and depth_camera must be in naoqi.cameras")
    if not 0.0 < spec.velocity_horizon <= 0.5 or not 0.001 <= spec.cycle <= 0.05 \
            or not 0.0 <= spec.command_latency <= 0.2:
        raise ProfileError(f"profile {source}: naoqi.velocity_horizon is in (0, 0.5] s, naoqi.cycle in "
                           "[0.001, 0.05] s, naoqi.command_latency in [0, 0.2] s")
    return spec


def parse_profile(data: dict[str, Any], source: str = "<dict>") -> RobotProfile:
    """Build a profile from parsed TOML, with errors naming the missing key."""
    try:
        m = _req(data, "model", source)
        c = _req(data, "control", source)
        wb = data.get("whole_body", {})
        arms = {n: _arm(n, a, wb, source) for n, a in data.get("arms", {}).items()}
        grippers = {
            n: GripperSpec(n, g["joint"], g["link"], float(g.get("speed", 1.0)),
                           tuple(g["grasp_region_center"]), tuple(g["grasp_region_half_extents"]),
                           tuple(g.get("grasp_axis", (0.0, 0.0, 1.0))),
                           float(g.get("grasp_max_angle_deg", 45.0)),
                           float(g.get("preshape_aperture", 1.0)),
                           tuple(tuple(float(c) for c in pt) for pt in g.get("preshape_points", ())),
                           _box(g.get("fist_box"), f"{source}: grippers.{n}.fist_box"))
            for n, g in data.get("grippers", {}).items()
        }
        heads = {n: _head(n, h, source) for n, h in data.get("heads", {}).items()}
        cameras = {
            n: CameraSpec(
                n, k["frame"], tuple(k.get("optical_rpy", (0.0, 0.0, 0.0))), int(k["width"]),
                int(k["height"]), float(k["hfov_deg"]), float(k["vfov_deg"]),
                float(k["min_range"]), float(k["max_range"]),
                k.get("default_resolution", "vga"),
                {r: (int(v[0]), int(v[1])) for r, v in k.get("resolutions", {}).items()},
                {a: float(b) for a, b in k.get("noise", {}).items()},
            )
            for n, k in data.get("cameras", {}).items()
        }
        whole_body = WholeBodySpec(
            float(wb.get("self_collision_margin", 0.01)), float(wb.get("self_collision_trigger", 0.05)),
            tuple(wb.get("support_frames", ())),
            tuple((float(x), float(y)) for x, y in wb.get("foot_polygon", ())),
            float(wb.get("com_margin", 0.02)), str(wb.get("gaze_frame", "")),
        )
        profile = RobotProfile(
            name=_req(data, "name", source),
            model=ModelSpec(m["distribution"], m["urdf"], m["base_link"], m["floor_frame"],
                            tuple(m.get("sim_no_collision", ())), tuple(m.get("sim_frozen", ()))),
            control=control_spec(c, source),
            arms=arms, grippers=grippers, heads=heads, cameras=cameras,
            postures={k: {j: float(v) for j, v in p.items()}
                      for k, p in data.get("postures", {}).items()},
            whole_body=whole_body, source=source,
            markers={n: MarkerSpec(n, k["frame"], tuple(float(v) for v in k["xyz"]),
                                   tuple(float(v) for v in k["rpy"]), str(k["dictionary"]), int(k["id"]),
                                   float(k["size"]))
                     for n, k in data.get("markers", {}).items()},
            naoqi=_naoqi(data.get("naoqi", {}), cameras, source),
        )
    except KeyError as e:
        raise ProfileError(f"profile {source}: missing key {e}") from None
    profile._check_references()
    return profile


def available_profiles() -> list[str]:
    return sorted(p.stem for p in PROFILE_DIR.glob("*.toml"))


def load_profile(name_or_path: str | Path = "romeo") -> RobotProfile:
    """Load a profile by name (``romeo``) or from a TOML file path."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = PROFILE_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        raise ProfileError(
            f"no robot profile '{name_or_path}'; available: {', '.join(available_profiles())}"
        )
    with path.open("rb") as f:
        try:
            data = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ProfileError(f"{path}: not valid TOML ({e})") from None
    return parse_profile(data, str(path))
