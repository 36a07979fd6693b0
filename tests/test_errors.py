"""Bad input gets a clear error that says what to do."""

from __future__ import annotations

import json
from importlib import metadata

import pytest

from romeo_sdk import open_robot, parse_uri
from romeo_sdk.errors import (
    BackendNotFoundError,
    BackendUnavailableError,
    DoorSpecError,
    ModelNotFoundError,
)
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles import load_profile
from romeo_sdk.world.door_spec import DoorSpec


def test_unknown_backend_lists_installed_ones():
    with pytest.raises(BackendNotFoundError) as e:
        open_robot("gazebo://localhost")
    assert "gazebo" in str(e.value) and "pybullet" in str(e.value)


def test_registered_placeholders_say_not_implemented(monkeypatch):
    """A backend registered before it works (``available = False``) is refused by name, saying so."""
    from romeo_sdk.hardware import Backend

    class Placeholder(Backend):
        name, description, available = "future", "a robot to come", False

        def create(self, uri, options):
            raise AssertionError("a placeholder is never created")

    monkeypatch.setattr("romeo_sdk.registry.load_backend", lambda name: Placeholder())
    with pytest.raises(BackendUnavailableError, match="not implemented yet"):
        open_robot("future://127.0.0.1:9559")


@pytest.mark.parametrize("uri,scheme,target,query", [
    ("pybullet", "pybullet", "", {}),
    ("pybullet?gui=1", "pybullet", "", {"gui": "1"}),
    ("replay:run.mcap?speed=2", "replay", "run.mcap", {"speed": "2"}),
    ("naoqi://127.0.0.1:9559", "naoqi", "127.0.0.1:9559", {}),
])
def test_uri_parsing(uri, scheme, target, query):
    u = parse_uri(uri)
    assert (u.scheme, u.target, u.query) == (scheme, target, query)


@pytest.mark.parametrize("text,match", [
    ("{not json", "malformed"),
    ("[1, 2]", "JSON object"),
    ('{"width": "wide"}', "finite number"),
    ('{"width": 3.0}', "width"),
    ('{"hinge_side": "top"}', "hinge_side"),
    ('{"colour": "red"}', "unknown key"),
    ('{"handle": {"kind": "mesh", "mesh_dir": "/nonexistent"}}', "mesh handle"),
    ('{"latch": {"unlock_angle": 2.0}}', "latch"),
])
def test_malformed_doorspec_json(text, match):
    with pytest.raises(DoorSpecError, match=match):
        DoorSpec.from_json(text)


def test_missing_doorspec_file(tmp_path):
    with pytest.raises(DoorSpecError, match="not found"):
        DoorSpec.load(tmp_path / "nope.json")


def test_example_robot_data_missing(monkeypatch):
    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "distribution", missing)
    with pytest.raises(ModelNotFoundError, match="pip install example-robot-data"):
        KinematicModel(load_profile("romeo"))


def test_cli_reports_errors_without_traceback(tmp_path, capsys):
    from romeo_sdk.cli.main import main

    bad = tmp_path / "door.json"
    bad.write_text(json.dumps({"width": -1}))
    assert main(["snapshot", "--door", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "width" in err and "Traceback" not in err
    assert main(["snapshot", "--backend", "nosuch", "--out", str(tmp_path / "o")]) == 2
    assert "installed backends" in capsys.readouterr().err


@pytest.mark.parametrize("box", [[[0.0, 0.0], [0.1, 0.1]], [[0.1, 0.0, 0.0], [0.0, 0.1, 0.1]], "fist"])
def test_a_malformed_fist_box_names_the_profile_key(tmp_path, box):
    import tomllib

    from romeo_sdk.errors import ProfileError
    from romeo_sdk.profiles.profile import PROFILE_DIR, parse_profile

    data = tomllib.loads((PROFILE_DIR / "romeo.toml").read_text())
    assert parse_profile(data).grippers["right_hand"].fist_box is not None
    data["grippers"]["right_hand"]["fist_box"] = box
    with pytest.raises(ProfileError, match=r"grippers\.right_hand\.fist_box"):
        parse_profile(data, "romeo.toml")
