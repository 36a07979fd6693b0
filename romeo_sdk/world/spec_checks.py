"""What a DoorSpec may hold: each field's type and physical range, checked by ``DoorSpec.validate``.

The simulator takes any number it is handed. A door of -5 kg or a hinge that
opens 1e9 rad does not fail where it was written but as an episode that makes
no sense ("still latched or locked"), and a string where a number belongs as a
traceback deep in a backend. So every field is held to its type and to a range
a real door (or the room around it) can have, wide enough for every door
``DoorSpec.random`` draws and every placement the evaluations set: perception's
robot stands up to 3.4 m aside, out of view, and the control benchmark's 1.2 m
back. The ranges are documented in docs/simulation.md.
"""

from __future__ import annotations

import math
import numbers
import os
import stat
import types
import typing
from dataclasses import fields
from functools import cache
from typing import Any, Literal

import numpy as np

from romeo_sdk.errors import DoorSpecError
from romeo_sdk.world.files import stl_problem

# the spec is taken as it comes (a DoorSpec, its HandleSpec), not imported: door_spec imports this module
DoorSpec = Any
HandleSpec = Any

#: field -> (lowest, highest, unit): the closed range ``DoorSpec.validate`` accepts
RANGES: dict[str, tuple[float, float, str]] = {
    "width": (0.5, 1.3, "m"),
    "height": (1.5, 2.5, "m"),  # the simulated wall is 2.6 m high
    "thickness": (0.01, 0.1, "m"),
    "hinge_damping": (0.0, 50.0, "N m s/rad"),
    "hinge_friction": (0.0, 20.0, "N m"),
    "max_open": (0.1, math.pi, "rad"),  # past pi the panel would swing into the wall
    "mass": (1.0, 150.0, "kg"),
    "wall_thickness": (0.05, 0.6, "m"),
    "frame_width": (0.01, 0.3, "m"),
    "latch.unlock_angle": (0.02, 1.5, "rad"),
    "latch.handle_max_angle": (0.05, math.pi / 2, "rad"),
    "latch.spring_stiffness": (0.0, 10.0, "N m/rad"),
    "latch.spring_preload": (0.0, 5.0, "N m"),
    "latch.holding_torque": (1.0, 10000.0, "N m"),
    "handle.height": (0.3, 1.8, "m"),
    "handle.inset": (0.03, 0.6, "m"),  # and less than half the width
    "handle.lever_length": (0.04, 0.25, "m"),
    "handle.grip_diameter": (0.008, 0.05, "m"),
    "handle.standoff": (0.015, 0.15, "m"),
    "handle.rose_diameter": (0.02, 0.15, "m"),
    "handle.mesh_scale": (1e-5, 1.0, "m per file unit"),
    "handle.mass": (0.01, 5.0, "kg"),
    "robot.forward": (0.1, 1.5, "m"),
    "robot.lateral": (-4.0, 4.0, "m"),  # the simulated floor is 8 m square
    "robot.yaw": (-math.pi / 2, math.pi / 2, "rad"),
}

_PARTS = ("latch", "handle", "robot")


def check_door_spec(spec: DoorSpec) -> None:
    """``DoorSpecError`` naming the first field that is of the wrong type, out of range, or at odds with another."""
    _check_types(spec)
    for name, (lo, hi, unit) in RANGES.items():
        v = _value(spec, name)
        if not lo <= v <= hi:
            raise _bad(f"{name} = {_show(v)} {unit}: must be within {_range(lo, hi, unit)}")
    _check_relations(spec)
    if spec.handle.kind == "mesh":
        _check_mesh(spec.handle)


def float_fields(obj: Any) -> list[str]:
    """The fields of ``obj``'s dataclass declared ``float`` (a JSON integer there is read as a float)."""
    hints = _hints(type(obj))
    return [f.name for f in fields(obj) if hints[f.name] is float]


# ------------------------------------------------------------------ types
@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _check_types(spec: DoorSpec) -> None:
    for prefix, obj in (("", spec), *((p + ".", getattr(spec, p)) for p in _PARTS)):
        hints = _hints(type(obj))
        for f in fields(obj):
            problem = _type_problem(hints[f.name], getattr(obj, f.name))
            if problem:
                raise _bad(f"{prefix}{f.name} {problem}")


def _type_problem(hint: Any, v: Any) -> str | None:
    """Why ``v`` cannot stand where ``hint`` is declared, or ``None``."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is float:
        return None if _finite(v) else f"must be a finite number, not {_show(v)}"
    if hint is bool:
        return None if isinstance(v, bool) else f"must be true or false, not {_show(v)}"
    if hint is str:
        return None if isinstance(v, str) else f"must be a string, not {_show(v)}"
    if origin is Literal:
        return None if isinstance(v, str) and v in args else f"must be {'|'.join(sorted(args))}, not {_show(v)}"
    if origin is list and args == (str,):
        ok = isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v)
        return None if ok else f"must be a list of file names, not {_show(v)}"
    if origin is list and args == (float,):
        ok = isinstance(v, (list, tuple)) and len(v) == 3 and all(_finite(x) for x in v)
        return None if ok else f"must be 3 finite numbers [x, y, z], not {_show(v)}"
    if origin in (types.UnionType, typing.Union) and set(args) == {int, type(None)}:
        ok = v is None or (_integer(v) and v >= 0)
        return None if ok else f"must be a whole number >= 0 or null, not {_show(v)}"
    if isinstance(hint, type):
        return None if isinstance(v, hint) else f"must be a {hint.__name__}, not {_show(v)}"
    raise TypeError(f"spec_checks has no check for a field declared {hint!r}")


def _integer(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_))


def _finite(v: Any) -> bool:
    if isinstance(v, (bool, np.bool_)):
        return False  # true is no width, whatever Python's bool subclasses
    if _integer(v):
        return True  # however large: the range then refuses it, without a float overflow
    return isinstance(v, numbers.Real) and math.isfinite(v)


# ------------------------------------------------------------- relations
def _check_relations(s: DoorSpec) -> None:
    h, latch = s.handle, s.latch
    rules = [
        (h.inset < s.width / 2, f"handle.inset = {_show(h.inset)} m: must be less than half the width "
                                f"({s.width / 2:g} m)"),
        (h.height < s.height, f"handle.height = {_show(h.height)} m: must be below the door's top "
                              f"(height {s.height:g} m)"),
        (latch.unlock_angle < latch.handle_max_angle,
         f"latch.unlock_angle = {_show(latch.unlock_angle)} rad: must be less than latch.handle_max_angle "
         f"({latch.handle_max_angle:g} rad, the handle's stop), or no turn of the handle frees the door"),
        (s.hinge_friction < latch.holding_torque,
         f"latch.holding_torque = {_show(latch.holding_torque)} N m: must exceed hinge_friction "
         f"({s.hinge_friction:g} N m), or the latch holds the door no better than its hinge"),
        (s.wall_thickness >= s.thickness, f"wall_thickness = {_show(s.wall_thickness)} m: must be at least "
                                          f"the door's thickness ({s.thickness:g} m)"),
        (h.standoff > h.grip_diameter / 2, f"handle.standoff = {_show(h.standoff)} m: must exceed the grip's "
                                           f"radius ({h.grip_diameter / 2:g} m), or the grip sinks into the door"),
        (h.rose_diameter / 2 <= h.inset, f"handle.rose_diameter = {_show(h.rose_diameter)} m: must be at most "
                                         f"twice handle.inset ({2 * h.inset:g} m), or the rose overhangs the edge"),
    ]
    for ok, msg in rules:
        if not ok:
            raise _bad(msg)
    a, ld = _unit(h.mesh_axis), _unit(h.mesh_lever_dir)
    if a is None:
        raise _bad(f"handle.mesh_axis = {list(h.mesh_axis)}: must not be zero (the handle's turning axis)")
    if ld is None or np.linalg.norm(ld - a * (ld @ a)) < 1e-6:
        raise _bad(f"handle.mesh_lever_dir = {list(h.mesh_lever_dir)}: must be a direction off "
                   f"handle.mesh_axis {list(h.mesh_axis)} (the way the lever points from that axis)")


def _unit(v: list[float]) -> np.ndarray | None:
    a = np.asarray(v, float)
    a = a / np.abs(a).max() if np.abs(a).max() > 0 else a  # no overflow of the norm of 1e300s
    n = np.linalg.norm(a)
    return a / n if n > 0 else None


def _check_mesh(h: HandleSpec) -> None:
    """Every part a binary STL with triangles: PyBullet crashes the process on anything else."""
    if not h.mesh_dir:
        raise _bad("mesh handle: handle.mesh_dir is empty; give the folder of the handle's STL parts")
    try:
        is_dir = stat.S_ISDIR(os.stat(h.mesh_dir).st_mode)
    except OSError:
        raise _bad(f"mesh handle: handle.mesh_dir '{h.mesh_dir}' not found") from None
    if not is_dir:
        raise _bad(f"mesh handle: handle.mesh_dir '{h.mesh_dir}' is not a folder (of the handle's STL parts)")
    paths = h.mesh_paths()
    if not paths:
        raise _bad(f"mesh handle: no STL files in '{h.mesh_dir}'")
    for p in paths:
        problem = stl_problem(p)
        if problem:
            raise _bad(f"mesh handle: {p} {problem}")


# ------------------------------------------------------------------ words
def _value(spec: DoorSpec, name: str) -> Any:
    obj = spec
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def _bad(msg: str) -> DoorSpecError:
    return DoorSpecError(f"invalid DoorSpec: {msg}")


def _range(lo: float, hi: float, unit: str) -> str:
    text = f"{lo:g} to {hi:g} {unit}"
    return text + (f" ({math.degrees(lo):.4g} to {math.degrees(hi):.4g} deg)" if unit == "rad" else "")


def _show(v: Any) -> str:
    """``v`` as the JSON it came from, short: a message stays one line, whatever the file held."""
    if v is None:
        return "null"
    if isinstance(v, (bool, np.bool_)):
        return f"{str(bool(v)).lower()} (a boolean)"
    if isinstance(v, str):
        return f"{_cut(repr(v))} (a string)"
    if isinstance(v, numbers.Number):
        return _cut(str(v))
    if isinstance(v, dict):
        return "an object"
    if isinstance(v, (list, tuple)):
        if len(v) <= 3 and all(isinstance(x, numbers.Number) for x in v):
            return _cut("[" + ", ".join(_show(x) for x in v) + "]")
        return f"a list of {len(v)}"
    return f"a {type(v).__name__}"


def _cut(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."
