"""DoorSpec under abuse: every bad file and every door no one could build is refused by name, in one line.

Nothing here simulates: a bad spec must be refused where it is read, before a
simulator starts (PyBullet itself crashes the process on a mesh that is not a
binary STL), and the doors the evaluation draws must all still pass.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import struct
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from romeo_sdk.cli.main import main
from romeo_sdk.errors import DoorSpecError
from romeo_sdk.world.door_spec import DoorSpec, HandleSpec, LatchSpec, RobotPlacement
from romeo_sdk.world.files import stl_problem
from romeo_sdk.world.spec_checks import RANGES
from tests.conftest import mesh_handle_dirs


def binary_stl(path: Path, triangles: np.ndarray) -> Path:
    """A binary STL of ``triangles`` (n x 3 x 3, file units), as CAD tools write them."""
    tri = np.asarray(triangles, np.float32).reshape(-1, 3, 3)
    rows = [np.concatenate([np.zeros(3, np.float32), t.ravel()]).tobytes() + b"\0\0" for t in tri]
    path.write_bytes(b"\0" * 80 + struct.pack("<I", len(tri)) + b"".join(rows))
    return path


def lever_handle(folder: Path) -> Path:
    """A handle folder of one binary STL part, a lever 80 mm along -x standing 40 mm off the door."""
    folder.mkdir()
    binary_stl(folder / "body_1.stl", [[[0, 0, 0], [-80, 5, 40], [-80, -5, 40]],
                                       [[0, 0, 0], [0, 10, 40], [-80, 5, 40]]])
    return folder


@pytest.fixture
def no_hang():
    """Fail, not hang, where a test's file is opened for reading that must not be (a FIFO blocks)."""
    def blocked(*_):
        raise TimeoutError("the command blocked reading the file")

    old = signal.signal(signal.SIGALRM, blocked)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.fixture
def no_simulator(monkeypatch):
    """Any robot opened (a simulator started) fails the test: the spec must be refused before."""
    def opened(*a, **k):
        raise AssertionError("a robot was opened before the DoorSpec was refused")

    monkeypatch.setattr("romeo_sdk.registry.open_robot", opened)


def _write(tmp_path: Path, case: str) -> str:
    p = tmp_path / "door.json"
    if case == "not_utf8":
        p.write_bytes(b'{"width": 0.8, "hinge_side": "l\xe9ft"}')
    elif case == "nested_200000":
        p.write_text("[" * 200_000 + "]" * 200_000)
    elif case == "over_1mb":
        p.write_text('{"width": 0.8' + " " * (2 << 20) + "}")
    elif case == "directory":
        p.mkdir()
    elif case == "fifo":
        os.mkfifo(p)
    elif case == "dev_zero":
        return "/dev/zero"
    elif case in ("broken_stl", "ascii_stl"):
        d = tmp_path / "handle"
        d.mkdir()
        body = (b"solid h\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
                b"endfacet\nendsolid h\n") if case == "ascii_stl" else os.urandom(3000)
        (d / "body_1.stl").write_bytes(body)
        p.write_text(json.dumps({"handle": {"kind": "mesh", "mesh_dir": str(d)}}))
    else:
        p.write_text(case)
    return str(p)


@pytest.mark.parametrize("case,message", [
    ("not_utf8", r"door\.json is not UTF-8 text \(byte 0xe9 at offset 31\)"),
    ("nested_200000", r"door\.json: DoorSpec JSON is nested too deeply to read"),
    ('{"seed": "five"}', r"invalid DoorSpec: seed must be a whole number >= 0 or null, not 'five' \(a string\)"),
    ('{"mass": -5}', r"invalid DoorSpec: mass = -5 kg: must be within 1 to 150 kg"),
    ('{"wall_thickness": -0.2}', r"invalid DoorSpec: wall_thickness = -0.2 m: must be within 0.05 to 0.6 m"),
    ('{"max_open": 1e9}', r"invalid DoorSpec: max_open = 1000000000.0 rad: must be within 0.1 to 3.14159 rad "
                          r"\(5.73 to 180 deg\)"),
    ('{"width": NaN}', r"invalid DoorSpec: width must be a finite number, not nan"),
    ('{"width": true}', r"invalid DoorSpec: width must be a finite number, not true \(a boolean\)"),
    ('{"latch": {"locked": "no"}}', r"invalid DoorSpec: latch\.locked must be true or false, not 'no' \(a string\)"),
    ('{"seed": 1' + "0" * 5000 + "}", r"DoorSpec JSON is malformed: Exceeds the limit \(4300 digits\)"),
    ("over_1mb", r"DoorSpec file \S+door\.json is 2\.0 MB, over the 1\.0 MB limit: give a DoorSpec JSON file"),
    ("directory", r"DoorSpec file \S+door\.json is a directory, not a file: give a DoorSpec JSON file"),
    ("fifo", r"DoorSpec file \S+door\.json is a FIFO \(named pipe\), not a file"),
    ("dev_zero", r"DoorSpec file /dev/zero is a character device, not a file"),
    ("broken_stl", r"invalid DoorSpec: mesh handle: \S+body_1\.stl is not a binary STL: its header declares \d+ "
                   r"triangles, which take \d+ bytes, but it has 3000"),
    ("ascii_stl", r"mesh handle: \S+body_1\.stl is an ASCII STL; the simulator reads binary STL only"),
], ids=["not_utf8", "nested_200000", "seed_five", "mass_-5", "wall_thickness_-0.2", "max_open_1e9", "width_nan",
        "width_true", "locked_no", "seed_5000_digits", "over_1mb", "directory", "fifo", "dev_zero", "broken_stl",
        "ascii_stl"])
def test_romeo_door_refuses_a_bad_spec_file_in_one_line_before_any_simulator_starts(
        case, message, tmp_path, capsys, no_hang, no_simulator):
    assert main(["door", "--door", _write(tmp_path, case)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("romeo: error: ") and err.count("\n") == 1, err[:500]
    assert len(err) < 400 and "Traceback" not in err
    assert re.search(message, err), err


def test_a_good_spec_file_reaches_the_simulator_as_written(tmp_path, monkeypatch):
    """The other side of the test above: what passes the checks is what the robot is opened on."""
    opened = {}

    def open_robot(uri, *a, world=None, seed=0, **k):
        opened.update(uri=uri, world=world, seed=seed)
        raise AssertionError("stop here")

    monkeypatch.setattr("romeo_sdk.registry.open_robot", open_robot)
    spec = DoorSpec.random(7)
    path = tmp_path / "door.json"
    spec.save(path)
    with pytest.raises(AssertionError, match="stop here"):
        main(["door", "--door", str(path)])
    assert opened == {"uri": "pybullet", "world": spec, "seed": 7}


def test_proc_files_are_read_capped_and_an_unreadable_one_is_named(tmp_path):
    """``/proc`` files are regular files of size 0 by their stat; one reads nothing but EIO."""
    if not Path("/proc/self/mem").exists():
        pytest.skip("no /proc")
    with pytest.raises(DoorSpecError, match=r"DoorSpec file /proc/self/mem cannot be read \(Input/output error\)"):
        DoorSpec.load("/proc/self/mem")
    with pytest.raises(DoorSpecError, match=r"/proc/self/status: DoorSpec JSON is malformed"):
        DoorSpec.load("/proc/self/status")


# ----------------------------------------------------------- validate(): ranges
def _set(spec: DoorSpec, name: str, value) -> DoorSpec:
    obj = spec
    *parts, last = name.split(".")
    for part in parts:
        obj = getattr(obj, part)
    setattr(obj, last, value)
    return spec


@pytest.mark.parametrize("name", sorted(RANGES))
def test_validate_refuses_every_field_below_or_above_its_range(name):
    lo, hi, unit = RANGES[name]
    step = max(1e-3, 0.01 * abs(hi - lo))
    for value in (lo - step, hi + step):
        with pytest.raises(DoorSpecError) as e:
            _set(DoorSpec(), name, value).validate()
        assert str(e.value).startswith(f"invalid DoorSpec: {name} = {value} {unit}: must be within {lo:g} to {hi:g}")
    for bad in (math.nan, math.inf, -math.inf, True, "1.0", None, [1.0]):
        with pytest.raises(DoorSpecError, match=rf"^invalid DoorSpec: {name} must be a finite number, not "):
            _set(DoorSpec(), name, bad).validate()


def test_validate_accepts_each_range_bound():
    """The bounds are inside the range, on a door whose other fields leave them room."""
    for name, (lo, hi, _) in RANGES.items():
        for value in (lo, hi):
            spec = _set(DoorSpec(width=1.3, height=2.5, thickness=0.01, wall_thickness=0.6,
                                 handle=HandleSpec(inset=0.075, grip_diameter=0.008, standoff=0.15,
                                                   rose_diameter=0.02)), name, value)
            if name == "latch.handle_max_angle" and value == lo:
                spec.latch.unlock_angle = RANGES["latch.unlock_angle"][0]  # below the stop, as it must be
            if name == "latch.unlock_angle" and value == hi:
                spec.latch.handle_max_angle = RANGES["latch.handle_max_angle"][1]
            assert spec.validate() is spec, (name, value)


@pytest.mark.parametrize("field,value,message", [
    ("hinge_side", "top", r"hinge_side must be left\|right, not 'top' \(a string\)"),
    ("opening", 1, r"opening must be pull\|push, not 1"),
    ("handle.kind", "knob", r"handle\.kind must be lever\|mesh\|none, not 'knob'"),
    ("handle.turn", None, r"handle\.turn must be down\|up, not null"),
    ("robot.shoulder", ["left"], r"robot\.shoulder must be left\|right, not a list of 1"),
    ("latch.locked", 1, r"latch\.locked must be true or false, not 1"),
    ("seed", -1, r"seed must be a whole number >= 0 or null, not -1"),
    ("seed", 1.5, r"seed must be a whole number >= 0 or null, not 1\.5"),
    ("seed", True, r"seed must be a whole number >= 0 or null, not true \(a boolean\)"),
    ("handle.mesh_dir", 5, r"handle\.mesh_dir must be a string, not 5"),
    ("handle.mesh_files", ["a.stl", 2], r"handle\.mesh_files must be a list of file names, not a list of 2"),
    ("handle.mesh_axis", [0.0, 1.0], r"handle\.mesh_axis must be 3 finite numbers \[x, y, z\], not \[0\.0, 1\.0\]"),
    ("handle.mesh_axis", [0.0, 0.0, math.nan], r"handle\.mesh_axis must be 3 finite numbers"),
    ("handle.mesh_lever_dir", "x", r"handle\.mesh_lever_dir must be 3 finite numbers \[x, y, z\], not 'x'"),
    ("latch", {}, r"latch must be a LatchSpec, not an object"),
])
def test_validate_names_the_field_and_the_type_it_was_given(field, value, message):
    with pytest.raises(DoorSpecError, match="^invalid DoorSpec: " + message):
        _set(DoorSpec(), field, value).validate()


@pytest.mark.parametrize("change,message", [
    (dict(width=0.6, handle=HandleSpec(inset=0.3)), r"handle\.inset = 0\.3 m: must be less than half the width"),
    (dict(height=1.6, handle=HandleSpec(height=1.7)), r"handle\.height = 1\.7 m: must be below the door's top"),
    (dict(latch=LatchSpec(unlock_angle=1.2, handle_max_angle=1.0)),
     r"latch\.unlock_angle = 1\.2 rad: must be less than latch\.handle_max_angle"),
    (dict(hinge_friction=5.0, latch=LatchSpec(holding_torque=5.0)),
     r"latch\.holding_torque = 5\.0 N m: must exceed hinge_friction"),
    (dict(thickness=0.08, wall_thickness=0.06), r"wall_thickness = 0\.06 m: must be at least the door's thickness"),
    (dict(handle=HandleSpec(grip_diameter=0.04, standoff=0.018)), r"handle\.standoff = 0\.018 m: must exceed the grip"),
    (dict(handle=HandleSpec(inset=0.04, rose_diameter=0.1)), r"handle\.rose_diameter = 0\.1 m: must be at most twice"),
    (dict(handle=HandleSpec(mesh_axis=[0.0, 0.0, 0.0])), r"handle\.mesh_axis = \[0\.0, 0\.0, 0\.0\]: must not be zero"),
    (dict(handle=HandleSpec(mesh_lever_dir=[0.0, 0.0, -2.0])), r"handle\.mesh_lever_dir = .* must be a direction off"),
])
def test_validate_refuses_fields_at_odds_with_each_other(change, message):
    with pytest.raises(DoorSpecError, match="^invalid DoorSpec: " + message):
        DoorSpec(**change).validate()


def test_a_json_integer_reads_as_the_float_it_stands_for_and_round_trips():
    spec = DoorSpec.from_json('{"mass": 9, "handle": {"height": 1}, "seed": 3}')
    assert type(spec.mass) is float and type(spec.handle.height) is float and type(spec.seed) is int
    assert DoorSpec.from_json(spec.to_json()) == spec


# ------------------------------------------------------------------ meshes
def test_only_binary_stls_with_triangles_pass_as_handle_parts(tmp_path):
    """PyBullet 3.2 takes each of these down with a segmentation fault, so none may reach it."""
    good = binary_stl(tmp_path / "good.stl", [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    assert stl_problem(good) is None
    solid = binary_stl(tmp_path / "solid.stl", [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    solid.write_bytes(b"solid exported" + solid.read_bytes()[14:])  # a binary header may start "solid" too
    assert stl_problem(solid) is None
    empty = binary_stl(tmp_path / "empty.stl", np.zeros((0, 3, 3)))
    assert stl_problem(empty) == "is a binary STL of no triangles"
    cut = tmp_path / "cut.stl"
    cut.write_bytes(good.read_bytes()[:-10])
    assert stl_problem(cut).startswith("is not a binary STL: its header declares 1 triangles, which take 134")
    tiny = tmp_path / "tiny.stl"
    tiny.write_bytes(b"hello")
    assert stl_problem(tiny) == "is not a binary STL (5 bytes, less than an STL header)"
    nan = binary_stl(tmp_path / "nan.stl", [[[0, 0, 0], [math.nan, 0, 0], [0, 1, 0]]])
    assert stl_problem(nan) == "has vertices that are not finite numbers (NaN or inf)"
    point = binary_stl(tmp_path / "point.stl", np.ones((2, 3, 3)))
    assert stl_problem(point) == "has all its vertices at one point"
    (tmp_path / "dir.stl").mkdir()
    assert stl_problem(tmp_path / "dir.stl") == "is a directory, not a file"
    assert stl_problem(tmp_path / "none.stl") == "not found"
    for d in mesh_handle_dirs():  # the third-party handles the evaluations mix in
        assert all(stl_problem(p) is None for p in d.glob("*.stl")), d


def test_a_mesh_handle_folder_is_checked_for_what_it_is(tmp_path):
    def mesh(**kw) -> DoorSpec:
        return DoorSpec(handle=HandleSpec(kind="mesh", **kw))

    with pytest.raises(DoorSpecError, match=r"mesh handle: handle\.mesh_dir is empty"):
        mesh().validate()
    with pytest.raises(DoorSpecError, match=r"mesh handle: handle\.mesh_dir '\S+' not found"):
        mesh(mesh_dir=str(tmp_path / "nope")).validate()
    (tmp_path / "file").write_text("x")
    with pytest.raises(DoorSpecError, match=r"mesh handle: handle\.mesh_dir '\S+file' is not a folder"):
        mesh(mesh_dir=str(tmp_path / "file")).validate()
    with pytest.raises(DoorSpecError, match=r"mesh handle: no STL files in"):
        mesh(mesh_dir=str(tmp_path)).validate()
    d = lever_handle(tmp_path / "lever")
    assert mesh(mesh_dir=str(d)).validate().handle.kind == "mesh"
    with pytest.raises(DoorSpecError, match=r"mesh handle: \S+body_9\.stl not found"):
        mesh(mesh_dir=str(d), mesh_files=["body_1.stl", "body_9.stl"]).validate()


# ------------------------------------------------- the doors the code draws
def test_every_door_the_evaluations_draw_still_validates(tmp_path):
    """Doors 0-149 of `romeo eval door --seed 0` and `--seed 1`, mesh handles mixed in, and the placements the
    other evaluations and the stance give them: none is refused, and each reads back from its JSON as drawn."""
    from apps.door_opening.tools.eval_door import door_drawn
    from apps.door_opening.tools.stance import MAX_STEP_BACK
    from romeo_sdk.evaluation.perception_eval import sample_view
    from romeo_sdk.evaluation.servo_eval import _sample

    dirs = [str(d) for d in mesh_handle_dirs()] + [str(lever_handle(tmp_path / "lever"))]
    kinds = set()
    for seed in (0, 1):
        for index in range(150):
            spec = door_drawn(seed, index, dirs)
            kinds.add(spec.handle.kind)
            assert DoorSpec.from_json(spec.to_json()) == spec
            stepped = replace(spec, robot=replace(spec.robot, forward=spec.robot.forward + MAX_STEP_BACK + 0.01))
            stepped.validate()  # stand_clear steps back at most this far
    assert kinds == {"lever", "mesh"}
    for index in range(100):
        sample_view(0, index, [Path(d) for d in dirs]).spec.validate()  # the robot up to 3.4 m aside
        sample_view(0, index, [], only="no_handle").spec.validate()
        _sample(0, index)[1].validate()
    placed = DoorSpec.random(5)
    placed.robot = RobotPlacement(forward=1.2)  # bench control's and test_control's out-of-reach stance
    placed.validate()
