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
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from romeo_sdk.errors import RomeoError

from .config_sections import (
    DEG,
    ROBOT,
    ApproachConfig,
    BackdriveConfig,
    CloseConfig,
    GraspConfig,
    LocalizeConfig,
    LookConfig,
    MeterConfig,
    MotionConfig,
    PanelConfig,
    PbvsConfig,
    PlanConfig,
    PressConfig,
    PullConfig,
    ReleaseConfig,
    RetractConfig,
    TurnConfig,
    UnturnConfig,
)

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"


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

    def section_names(self) -> tuple[str, ...]:
        return tuple(SECTIONS)

    def section_items(self, section: str) -> list[tuple[str, Any]]:
        sub = getattr(self, section)
        return [(f.name, getattr(sub, f.name)) for f in fields(sub)]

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
            from .config_legacy import from_flat

            data = from_flat(data, DoorAppConfig.for_robot("romeo"))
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


__all__ = ["DEG", "ROBOT", "SECTIONS", "DoorAppConfig"]
