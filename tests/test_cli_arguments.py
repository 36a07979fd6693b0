"""Command-line values that cannot mean anything are usage errors (one line, exit 2), before anything runs."""

from __future__ import annotations

import pytest

from romeo_sdk.cli.arguments import SEED_MAX, seed
from romeo_sdk.cli.main import main


@pytest.mark.parametrize("argv, words", [
    (["door", "--door-seed", "-1"], "argument --door-seed: -1 is out of range: a seed is 0 to 4294967295"),
    (["door", "--seed", str(SEED_MAX + 1)], "argument --seed: 4294967296 is out of range"),
    (["eval", "door", "--seed", "five"], "argument --seed: 'five' is not an integer"),
    (["snapshot", "--door-seed", "1.5"], "argument --door-seed: '1.5' is not an integer"),
    (["naoqi-stub", "--door-seed", "-3"], "argument --door-seed: -3 is out of range"),
    (["bench", "safety", "--seed", "-1"], "argument --seed: -1 is out of range"),
])
def test_a_seed_numpy_cannot_take_is_a_usage_error(argv, words, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


def test_every_seed_numpy_takes_is_a_seed():
    assert [seed(s) for s in ("0", "7", str(SEED_MAX))] == [0, 7, SEED_MAX]


def test_a_door_file_for_a_robot_that_brings_its_own_door_is_refused_before_connecting(tmp_path, monkeypatch, capsys):
    import romeo_sdk.registry as registry

    def never(*a, **k):
        raise AssertionError("open_robot was called")

    monkeypatch.setattr(registry, "open_robot", never)
    spec = tmp_path / "door.json"
    spec.write_text("{}")
    assert main(["door", "--backend", "naoqi://127.0.0.1:9", "--door", str(spec)]) == 2
    err = capsys.readouterr().err
    assert "a DoorSpec builds a simulated door" in err and f"romeo naoqi-stub --door {spec}" in err
