"""`romeo replay --profile`: a recording made on a profile of one's own replays from the command line.

The recordings here are written by hand (joint states and hand readings, no
camera), so nothing is simulated; the re-run on them departs at once, which is
all a test of which profile it ran on needs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from romeo_sdk.cli.main import main
from romeo_sdk.interfaces.joints import JointState
from romeo_sdk.profiles import load_profile
from romeo_sdk.profiles.profile import PROFILE_DIR
from romeo_sdk.recording.recorder import Recorder


@pytest.fixture
def lefty(tmp_path) -> tuple[Path, Path]:
    """A profile 'lefty' (ROMEO's TOML under another name) and a short recording of an app run on it."""
    toml = tmp_path / "lefty.toml"
    toml.write_text((PROFILE_DIR / "romeo.toml").read_text().replace('name = "romeo"', 'name = "lefty"', 1))
    assert load_profile(toml).name == "lefty"
    prof = load_profile("romeo")
    names = tuple(j for arm in prof.arms.values() for j in arm.joints)
    rec = tmp_path / "lefty.mcap"
    r = Recorder(rec, {"robot": "lefty", "backend": "pybullet", "seed": "0", "clock_step": "0.005"})
    r.add_metadata("romeo.app", {"app": "door_opening", "close": "false", "config": "{}"})
    for i in range(3):
        r.log_joints(JointState(names, np.zeros(len(names)), np.zeros(len(names)), 0.01 * i))
        for g in prof.grippers.values():
            r.log_hand(g.joint, 0.01 * i, 1.0, False)
    r.close()
    return rec, toml


def test_a_recording_on_a_profile_not_installed_asks_for_its_file(lefty, capsys):
    rec, _ = lefty
    assert main(["replay", str(rec)]) == 2
    err = capsys.readouterr().err
    assert err == (f"romeo: error: {rec} was recorded on robot profile 'lefty', which is not installed here: "
                   "give its TOML file with --profile PATH\n")


def test_a_profile_other_than_the_recorded_one_is_refused_naming_both(lefty, capsys):
    rec, _ = lefty
    assert main(["replay", str(rec), "--profile", "romeo"]) == 2
    err = capsys.readouterr().err
    assert err == (f"romeo: error: {rec} was recorded on robot profile 'lefty', but --profile romeo is 'romeo': "
                   "give that profile's name or TOML file, or leave --profile out\n")


def test_the_recorded_profile_given_by_its_file_re_runs_the_app(lefty, capsys):
    """The replay backend holds the profile to the recorded one, so a re-run at all means it got 'lefty'."""
    rec, toml = lefty
    assert main(["replay", str(rec), "--profile", str(toml), "--check"]) == 1  # departs: a hand-made recording
    out = capsys.readouterr()
    assert "romeo: error" not in out.err
    assert f"replay check of {rec}" in out.out and "DEPARTS" in out.out


def test_a_missing_profile_file_is_a_profile_error(lefty, capsys, tmp_path):
    rec, _ = lefty
    assert main(["replay", str(rec), "--profile", str(tmp_path / "nope.toml")]) == 2
    assert capsys.readouterr().err.startswith(f"romeo: error: no robot profile '{tmp_path / 'nope.toml'}'")
