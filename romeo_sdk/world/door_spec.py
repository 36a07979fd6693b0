"""DoorSpec: a latched door, its handle and where the robot stands, as plain data.

Frames. The door frame D has its origin on the hinge axis at floor level, on
the door face that looks at the robot; x_D is the door normal toward the
robot, z_D is up, y_D = z_D x x_D (the robot's right when it faces the door).
The panel spans y_D in [0, w] for a hinge on the robot's left, [-w, 0] for a
hinge on its right. The handle's rotation axis is the door normal, at
``inset`` from the free edge; its lever points from the axis toward the hinge.
Positive hinge angle always means "more open", positive handle angle "toward
unlatching".

Every spec round-trips through JSON, so any failing episode is reproducible
with ``--door spec.json``. What each field may hold (its type, its physical
range, its relations to the others) is ``spec_checks.RANGES`` and
``validate()``; the comments below give the ranges ``random`` draws from.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np

from romeo_sdk.errors import DoorSpecError
from romeo_sdk.world.files import MAX_SPEC_BYTES, FileRefusedError, read_small_file
from romeo_sdk.world.spec_checks import check_door_spec, float_fields

DEG = math.pi / 180


@dataclass
class LatchSpec:
    unlock_angle: float = 35 * DEG  # handle turn (rad) that frees the door: 25-45 deg
    handle_max_angle: float = 60 * DEG  # mechanical stop of the handle (rad)
    spring_stiffness: float = 0.8  # N m / rad, handle return spring
    spring_preload: float = 0.25  # N m holding the handle against its rest stop
    holding_torque: float = 300.0  # N m the engaged bolt resists
    locked: bool = False  # a key lock: turning the handle never frees the door


@dataclass
class HandleSpec:
    kind: Literal["lever", "mesh", "none"] = "lever"  # none: a bare door (perception tests)
    height: float = 1.0  # m, rotation axis above the floor
    inset: float = 0.07  # m, rotation axis from the door's free edge
    turn: Literal["down", "up"] = "down"  # how the lever's free end moves to unlatch
    # procedural lever
    lever_length: float = 0.12  # m, rotation axis to the free end: 0.09-0.15
    grip_diameter: float = 0.02  # m: 0.015-0.025
    standoff: float = 0.06  # m, door face to grip axis: 0.03-0.10
    rose_diameter: float = 0.055
    # mesh handle: STL parts that turn as one body
    mesh_dir: str = ""
    mesh_files: list[str] = field(default_factory=list)
    mesh_scale: float = 0.001  # file units to metres (DoorGym handles are in mm)
    mesh_axis: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])  # mesh coords
    mesh_lever_dir: list[float] = field(default_factory=lambda: [-1.0, 0.0, 0.0])
    mass: float = 0.3  # kg

    def mesh_paths(self) -> list[Path]:
        base = Path(self.mesh_dir)
        files = self.mesh_files or sorted(p.name for p in base.glob("*.stl"))
        return [base / f for f in files]


@dataclass
class RobotPlacement:
    """Robot base (on the floor, under the pelvis) relative to the handle.

    ``forward`` is the distance from the robot along its heading to the grip at
    rest, ``lateral`` the grip's offset to the robot's right of the
    ``shoulder`` line (the shoulder of the arm on that side of the profile),
    ``yaw`` the robot's heading relative to facing the door.
    """

    forward: float = 0.38
    lateral: float = 0.0
    yaw: float = 0.0
    shoulder: Literal["right", "left"] = "right"


@dataclass
class DoorSpec:
    width: float = 0.85  # m: 0.7-1.0
    height: float = 2.0
    thickness: float = 0.04
    hinge_side: Literal["left", "right"] = "left"  # as the robot sees it
    opening: Literal["pull", "push"] = "pull"  # pull = toward the robot
    hinge_damping: float = 0.5  # N m s / rad
    hinge_friction: float = 0.3  # N m
    max_open: float = 100 * DEG
    mass: float = 8.0
    latch: LatchSpec = field(default_factory=LatchSpec)
    handle: HandleSpec = field(default_factory=HandleSpec)
    robot: RobotPlacement = field(default_factory=RobotPlacement)
    wall_thickness: float = 0.12
    frame_width: float = 0.06
    seed: int | None = None  # the seed it was sampled from, if any

    # ------------------------------------------------------------------ checks
    def validate(self) -> DoorSpec:
        """``self``, or a ``DoorSpecError`` naming the field that no real door could have (``spec_checks.RANGES``).

        Checked here, where the spec is read, because the simulator takes any
        number: a negative mass fails minutes later as a door "still latched",
        a broken handle mesh takes the whole process down.
        """
        check_door_spec(self)
        return self

    # --------------------------------------------------------------- geometry
    @property
    def hinge_sign(self) -> int:
        """+1 when the panel spans +y_D (hinge on the robot's left), else -1."""
        return 1 if self.hinge_side == "left" else -1

    def handle_axis_point_D(self) -> np.ndarray:
        """The handle's rotation axis at the door face, in the door frame D (closed door)."""
        return np.array([0.0, self.hinge_sign * (self.width - self.handle.inset), self.handle.height])

    # ------------------------------------------------------------- random
    @classmethod
    def random(
        cls, seed: int, mesh_handle_dirs: list[str | Path] | None = None, mesh_share: float = 0.3
    ) -> DoorSpec:
        """A door ROMEO can reach, from a documented range.

        width U(0.70, 1.00); thickness U(0.035, 0.045); hinge left or right;
        pull-opening; hinge damping U(0.2, 1.0) N m s/rad and friction
        U(0.1, 0.5) N m; unlock angle U(25, 45) deg; handle height U(0.92,
        1.02) m, inset U(0.06, 0.08) m, lever U(0.09, 0.15) m, grip diameter
        U(0.015, 0.025) m, stand-off U(0.03, 0.10) m, turning down. With
        ``mesh_handle_dirs``, a share ``mesh_share`` of doors gets one of those
        meshes instead of a procedural lever.

        The robot stands where the arm on the hinge's side can follow the
        handle's arc, which then runs away from the body (NOTES 3: a 20 deg
        pull is ~25 cm along the arc, more than an arm brings back in front of
        the chest). For a hinge on its right the grip is U(0.44, 0.48) m ahead
        and U(-0.02, 0.04) m right of its right shoulder line, heading U(-3, 3)
        deg off the door normal (chosen with the door app's own planner over
        the whole arc, 12 doors per setting; straight ahead at 0.33-0.40 m,
        fewer than half reached); for a hinge on its left, the mirror image:
        U(0.44, 0.48) m ahead of its left shoulder and U(-0.04, 0.02) m right
        of that line. (Before the profile had a left arm, a left hinge put the
        grip U(0.19, 0.25) m right of the right shoulder, the robot turned
        U(17, 23) deg to its right, and the right hand pulled across the body:
        0.16 of those doors opened, against 0.42 of right hinges.)

        The draw does not know the robot's body: in front of a wide door the
        panel, opened, can pass through the resting arm. ``romeo eval door``
        and the CLI's drawn doors then step the robot back
        (the door app's ``tools.stance.stand_clear``).
        """
        rng = np.random.default_rng(seed)
        u = lambda a, b: float(rng.uniform(a, b))  # noqa: E731
        spec = cls(
            width=u(0.70, 1.00), thickness=u(0.035, 0.045),
            hinge_side="left" if rng.random() < 0.5 else "right", opening="pull",
            hinge_damping=u(0.2, 1.0), hinge_friction=u(0.1, 0.5),
            latch=LatchSpec(unlock_angle=u(25, 45) * DEG),
            handle=HandleSpec(height=u(0.92, 1.02), inset=u(0.06, 0.08), lever_length=u(0.09, 0.15),
                              grip_diameter=u(0.015, 0.025), standoff=u(0.03, 0.10)),
            seed=seed,
        )
        if spec.hinge_side == "left":
            spec.robot = RobotPlacement(forward=u(0.44, 0.48), lateral=-u(-0.02, 0.04), yaw=-u(-3, 3) * DEG,
                                        shoulder="left")
        else:
            spec.robot = RobotPlacement(forward=u(0.44, 0.48), lateral=u(-0.02, 0.04), yaw=u(-3, 3) * DEG)
        use_mesh = rng.random() < mesh_share
        pick = int(rng.integers(0, 1 << 30))
        if mesh_handle_dirs and use_mesh:
            d = sorted(str(p) for p in mesh_handle_dirs)[pick % len(mesh_handle_dirs)]
            spec.handle.kind = "mesh"
            spec.handle.mesh_dir = d
        return spec.validate()

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, sort_keys=True)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json() + "\n")

    @classmethod
    def from_dict(cls, data: Any) -> DoorSpec:
        if not isinstance(data, dict):
            raise DoorSpecError(f"a DoorSpec must be a JSON object, got {type(data).__name__}")
        sub = {"latch": LatchSpec, "handle": HandleSpec, "robot": RobotPlacement}
        kwargs: dict[str, Any] = {}
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise DoorSpecError(f"DoorSpec: unknown key(s) {unknown}; known: {sorted(known)}")
        for k, v in data.items():
            if k in sub:
                if not isinstance(v, dict):
                    raise DoorSpecError(f"DoorSpec.{k} must be an object, got {v!r}")
                sub_known = {f.name for f in fields(sub[k])}
                bad = sorted(set(v) - sub_known)
                if bad:
                    raise DoorSpecError(f"DoorSpec.{k}: unknown key(s) {bad}; known: {sorted(sub_known)}")
                try:
                    kwargs[k] = sub[k](**v)
                except TypeError as e:
                    raise DoorSpecError(f"DoorSpec.{k}: {e}") from None
            else:
                kwargs[k] = v
        spec = cls(**kwargs)
        spec.validate()
        _as_floats(spec)
        return spec

    @classmethod
    def from_json(cls, text: str) -> DoorSpec:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise DoorSpecError(f"DoorSpec JSON is malformed: {e.msg} at line {e.lineno} col {e.colno}") from None
        except RecursionError:
            raise DoorSpecError("DoorSpec JSON is nested too deeply to read (a DoorSpec nests objects two deep, "
                                "lists three)") from None
        except ValueError as e:  # an integer of more digits than Python converts
            raise DoorSpecError(f"DoorSpec JSON is malformed: {str(e).split(';')[0]}") from None
        return cls.from_dict(data)

    @classmethod
    def load(cls, path: str | Path) -> DoorSpec:
        """The spec in the JSON file ``path``; whatever else the path names is refused by what it is, unread."""
        p = Path(path)
        try:
            data = read_small_file(p, MAX_SPEC_BYTES)
        except FileRefusedError as e:
            raise DoorSpecError(f"DoorSpec file {p} {e}: give a DoorSpec JSON file "
                                "(romeo door --write-door FILE writes one)") from None
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            raise DoorSpecError(f"DoorSpec file {p} is not UTF-8 text (byte 0x{data[e.start]:02x} at offset "
                                f"{e.start}): a DoorSpec is JSON, saved as UTF-8") from None
        try:
            return cls.from_json(text)
        except DoorSpecError as e:
            raise DoorSpecError(f"{p}: {e}") from None


def _as_floats(spec: DoorSpec) -> None:
    """A JSON integer where a float is declared becomes that float, as a spec built in Python holds it."""
    for obj in (spec, spec.latch, spec.handle, spec.robot):
        for name in float_fields(obj):
            setattr(obj, name, float(getattr(obj, name)))
