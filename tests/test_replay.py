"""Replay: the door app re-run on its own recording, bit for bit, and recordings that are cut or corrupted."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from apps.door_opening import DoorOpeningApp
from romeo_sdk import open_robot
from romeo_sdk.cli.main import main
from romeo_sdk.errors import CommandError, ReplayEndedError, RomeoError
from romeo_sdk.recording.reader import Recording
from tests.recorded_runs import record_arm_run
from tests.test_door_app import door as door_spec

# the module fixture is built once: every test of this file runs in one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("replay")


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    """One door opening on PyBullet, recorded (the run a researcher brings home)."""
    path = tmp_path_factory.mktemp("replay") / "door.mcap"
    with open_robot("pybullet", world=door_spec(), seed=109, record=path) as robot:
        result = DoorOpeningApp(robot).run()
    assert result.success, result.one_line()
    assert robot.hardware.stats.dropped == 0
    return path, result


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory):
    """Four seconds of arm, hand and camera (four chunks): small enough to cut and corrupt many times over."""
    return record_arm_run(tmp_path_factory.mktemp("replay") / "short.mcap", ticks=400, camera_every=50)


def test_the_app_re_runs_bit_for_bit_on_its_recording_ten_times_over(episode, tmp_path):
    """The first re-run held to the recording stream by stream; all ten to it and to each other."""
    path, live = episode
    out = tmp_path / "repeat.json"
    assert main(["replay", str(path), "--check", "--repeat", "10", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    check = data["check"]
    assert check["ok"] and check["exact"] and check["ended_at_s"] is None
    streams = {s["name"]: s for s in check["streams"]}
    # everything the app did was compared: commands, phase events, handle estimates
    assert streams["commands/velocities"]["recorded"] > 1000
    assert streams["events/door_app"]["recorded"] >= 2 * len(live.phases)
    assert streams["transforms/handle_estimate"]["recorded"] >= 1
    for s in streams.values():
        assert s["compared"] == s["recorded"] and s["departures"] == 0 and s["max_diff"] == 0.0, s
    rerun = data["result"]
    assert rerun["success"] and rerun["door_angle_rad"] == live.door_angle_rad
    assert [p["name"] for p in rerun["phases"]] == [p.name for p in live.phases]
    assert data["replayed_s"] == pytest.approx(live.sim_time_s, abs=0.05)
    assert data["repeat"] == 10 and data["all_same"] and data["agree"]
    assert len(data["reruns"]) == 10 and all(r["ok"] and not r["first_departure"] for r in data["reruns"])
    assert len({r["digest"] for r in data["reruns"]}) == 1 and len(data["reruns"][0]["digest"]) == 64


def test_repeat_tells_re_runs_that_disagree_with_each_other(episode, tmp_path, monkeypatch, capsys):
    """A library that does not repeat (here: the plane fit jittered by an unseeded generator)."""
    from romeo_sdk.perception import plane

    path, _ = episode
    fit, jitter = plane.fit_plane, np.random.default_rng()

    def unrepeatable(points):
        n, d, rms = fit(points)
        n = n + jitter.normal(0.0, 1e-9, 3)
        return n / np.linalg.norm(n), d, rms

    monkeypatch.setattr(plane, "fit_plane", unrepeatable)
    out = tmp_path / "repeat.json"
    assert main(["replay", str(path), "--check", "--repeat", "2", "--json", str(out)]) == 1
    data = json.loads(out.read_text())
    assert not data["agree"] and not data["all_same"]
    assert len({r["digest"] for r in data["reruns"]}) == 2
    assert "DISAGREE with each other: 2 different outcomes" in capsys.readouterr().out


def test_repeat_must_be_a_positive_count(episode, capsys):
    assert main(["replay", str(episode[0]), "--repeat", "0"]) == 2
    assert "--repeat" in capsys.readouterr().err


def test_check_fails_when_a_perception_parameter_changes(episode, tmp_path, capsys):
    path, _ = episode
    out = tmp_path / "check.json"
    rc = main(["replay", str(path), "--check", "--set", "perception.plane_threshold=0.014", "--json", str(out)])
    assert rc == 1
    check = json.loads(out.read_text())["check"]
    assert not check["ok"]
    departed = [s for s in check["streams"] if s["departures"] or s["missing"]]
    assert departed and all(s["first_departure"] or s["missing"] for s in departed)
    assert "DEPARTS" in capsys.readouterr().out


def test_an_unknown_parameter_is_refused_before_anything_runs(episode, capsys):
    path, _ = episode
    assert main(["replay", str(path), "--set", "perception.plane_treshold=0.01"]) == 2
    assert "no parameter 'plane_treshold'" in capsys.readouterr().err


def test_romeo_door_runs_unchanged_on_the_replay_backend(episode, tmp_path, capsys):
    path, live = episode
    out = tmp_path / "door.json"
    assert main(["door", "--backend", f"replay:{path}", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "OPENED" in text and "SAME" in text
    assert json.loads(out.read_text())["door_angle_rad"] == live.door_angle_rad


def test_replay_answers_in_recorded_time_and_compares_commands(short_recording):
    rec = Recording.load(short_recording)
    assert rec.complete and rec.clock_step == pytest.approx(0.005)
    with open_robot(f"replay:{short_recording}") as r:
        assert r.ground_truth is None
        arm, clock = r.right_arm, r.clock
        i = arm.joint_names.index("RElbowYaw")
        q0 = arm.positions()[i]
        for _ in range(50):
            arm.command_velocities({"RElbowYaw": 0.3})
            r.right_hand.aperture()
            clock.sleep(0.01)
        # the recorded joint moved at the recorded rate; the replay moved nothing itself
        assert (arm.positions()[i] - q0) / 0.5 == pytest.approx(0.3, rel=0.15)
        r.camera.set_resolution("qvga")
        f = r.camera.read()
        assert f.stamp <= clock.now() and f.depth.dtype == np.float32 and f.rgb.shape == (240, 320, 3)
        arm.command_velocities({"RElbowYaw": -0.3})  # not what was recorded (the next was the final stop)
    report = r.hardware.replay_report()
    vel = next(s for s in report.streams if s.name == "commands/velocities")
    # the first command that departs is that last one, not any before it
    assert vel.departures >= 1 and "velocities command at 0.5000 s" in vel.first_departure and not report.ok


def test_replay_past_the_end_is_a_clear_error(short_recording):
    with open_robot(f"replay:{short_recording}") as r:
        r.clock.sleep(5.0)
        with pytest.raises(ReplayEndedError, match="end of"):
            r.right_arm.positions()
        assert r.hardware.replay_report().ended_at_s == pytest.approx(r.clock.now())


@pytest.mark.parametrize("uri,match", [
    ("replay:", "needs a recording"),
    ("replay:/nonexistent/run.mcap", "not found"),
    ("replay:{short}?speed=fast", "must be a number"),
    ("replay:{short}?loop=1", "no option loop"),
])
def test_bad_replay_uris_are_clear_errors(short_recording, uri, match):
    with pytest.raises(RomeoError, match=match):
        open_robot(uri.format(short=short_recording))


def test_a_recording_of_another_robot_is_refused(short_recording, tmp_path):
    from dataclasses import replace

    from romeo_sdk.profiles.profile import load_profile

    other = replace(load_profile("romeo"), name="pepper")
    with pytest.raises(RomeoError, match="recorded on robot 'romeo'"):
        open_robot(f"replay:{short_recording}", profile=other)


def test_a_file_without_an_app_run_says_how_to_make_one(short_recording, capsys):
    assert main(["replay", str(short_recording), "--check"]) == 2
    assert "romeo door --record" in capsys.readouterr().err


def _open_and_read(path) -> str:
    """Open a damaged recording as a replay and read from it; 'read', 'refused' or a traceback."""
    try:
        with open_robot(f"replay:{path}") as r:
            r.right_arm.positions()
            r.clock.sleep(0.05)
            r.right_arm.positions()
        return "read"
    except RomeoError:  # RecordingError, ReplayEndedError, CommandError: all say what is wrong
        return "refused"


def test_truncated_and_corrupted_recordings_replay_in_part_or_are_refused(short_recording, tmp_path):
    data = short_recording.read_bytes()
    rng = np.random.default_rng(0)
    cuts = sorted({int(x) for x in rng.integers(1, len(data), 30)} | {8, 100, len(data) - 1})
    outcomes = []
    for n in cuts:
        p = tmp_path / f"cut{n}.mcap"
        p.write_bytes(data[:n])
        t0 = time.perf_counter()
        outcomes.append(_open_and_read(p))
        assert time.perf_counter() - t0 < 10.0, f"cut at {n} took too long"
    for k in range(20):
        b = bytearray(data)
        for pos in rng.integers(0, len(b), 1 + k % 4):
            b[pos] ^= 0xFF
        p = tmp_path / f"flip{k}.mcap"
        p.write_bytes(bytes(b))
        t0 = time.perf_counter()
        outcomes.append(_open_and_read(p))
        assert time.perf_counter() - t0 < 10.0, f"flip {k} took too long"
    # a cut anywhere after the first chunk still replays what came before it
    assert outcomes[cuts.index(len(data) - 1)] == "read"
    assert outcomes[: len(cuts)].count("read") >= len(cuts) // 2
    assert set(outcomes) <= {"read", "refused"}


def test_a_run_cut_short_replays_up_to_where_it_ends(episode, tmp_path, capsys):
    path, _ = episode
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    assert main(["replay", str(cut), "--check"]) == 1
    out = capsys.readouterr()
    assert "went past the recording's end" in out.out
    assert "Traceback" not in out.err


def test_unknown_joint_on_replay_is_a_command_error(short_recording):
    with open_robot(f"replay:{short_recording}") as r, pytest.raises(CommandError, match="no state of joint"):
        r.hardware.read_joints(["LeftEar"])
