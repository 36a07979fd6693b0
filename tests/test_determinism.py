"""A seeded run repeats bit for bit: in another process, beside a busy one, and across a whole evaluation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.cli.main import main
from romeo_sdk.evaluation.result_diff import diff_results, strip_timings
from romeo_sdk.recording.diff import diff_recordings

# the module fixture is built once: every test of this file runs in one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("determinism")

# a bounded busy loop: the machine is loaded for at most this long, whatever happens to the test
BUSY = "import time\nend = time.monotonic() + {s}\nwhile time.monotonic() < end:\n    pass\n"


def _romeo(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONHASHSEED": "random"}  # set iteration order must not matter either
    return subprocess.Popen([sys.executable, "-m", "romeo_sdk.cli.main", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_seeded_door_run_repeats_bit_for_bit_in_another_process_beside_a_busy_one(tmp_path):
    quiet = _romeo("door", "--door-seed", "5", "--json", str(tmp_path / "a.json"), "--record", str(tmp_path / "a.mcap"))
    busy = [subprocess.Popen([sys.executable, "-c", BUSY.format(s=240)]) for _ in range(2)]
    try:
        loaded = _romeo("door", "--door-seed", "5", "--json", str(tmp_path / "b.json"),
                        "--record", str(tmp_path / "b.mcap"))
        outs = [p.communicate(timeout=600) for p in (quiet, loaded)]
    finally:
        for p in busy:
            p.kill()
            p.wait()
    for p, (_, err) in zip((quiet, loaded), outs, strict=True):
        assert p.returncode == 0, err[-2000:]
    a, b = (json.loads((tmp_path / f"{n}.json").read_text()) for n in "ab")
    assert a["success"] and len(a["phases"]) >= 8 and a["ground_truth"]["hinge_rad"] > 0.3
    # the episode JSON: phase times, outcome, perceived and true door angle, every float to the bit
    assert strip_timings(a) == strip_timings(b)
    # and the recordings: every command, phase event and estimate, every joint sample and camera frame
    report = diff_recordings(tmp_path / "a.mcap", tmp_path / "b.mcap")
    assert report.ok and report.exact, report.render()
    streams = {s.name: s for s in report.streams}
    assert streams["commands/velocities"].compared > 1000 and streams["sensors/joints"].compared > 10000
    assert main(["diff", str(tmp_path / "a.mcap"), str(tmp_path / "b.mcap")]) == 0


@pytest.fixture(scope="module")
def two_evals(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    paths = [out / "a.json", out / "b.json"]
    for p in paths:
        assert main(["eval", "door", "--doors", "2", "--workers", "2", "--json", str(p)]) == 0
    return paths


def test_two_door_evaluations_give_the_same_doors_to_the_bit(two_evals):
    a, b = (json.loads(p.read_text()) for p in two_evals)
    ra, rb = ({r["index"]: r for r in x["episodes"]} for x in (a, b))
    assert sorted(ra) == sorted(rb) == list(range(2))
    assert any(r["success"] for r in ra.values())
    for i in ra:
        for key in ("success", "failed_phase", "failure_reason", "sim_time_s", "hinge_rad", "app_door_angle",
                    "rest_error_rad"):
            assert ra[i][key] == rb[i][key], (i, key, ra[i][key], rb[i][key])
        assert [(p["name"], p["outcome"], p["sim_time_s"]) for p in ra[i]["phases"]] == \
            [(p["name"], p["outcome"], p["sim_time_s"]) for p in rb[i]["phases"]]
    assert main(["diff", str(two_evals[0]), str(two_evals[1])]) == 0


def test_diff_names_the_door_whose_angle_moved_by_one_ulp(two_evals, tmp_path, capsys):
    data = json.loads(two_evals[0].read_text())
    row = data["episodes"][1]
    row["hinge_rad"] = float(np.nextafter(row["hinge_rad"], 1.0))
    changed = tmp_path / "changed.json"
    changed.write_text(json.dumps(data))
    diffs, items = diff_results(json.loads(two_evals[0].read_text()), data)
    assert items == len(data["episodes"]) == 2 and len(diffs) == 1
    assert diffs[0].startswith(f"door {row['index']} (ours): hinge_rad")
    assert main(["diff", str(two_evals[0]), str(changed)]) == 1
    assert "DIFFERS" in capsys.readouterr().out


def _short_run(path: Path, speed: float) -> None:
    with open_robot("pybullet", seed=3, record=path) as r:
        for i in range(30):
            r.right_arm.command_velocities({"RElbowYaw": speed if i < 20 else 0.0})
            r.clock.sleep(0.01)


def test_diff_of_recordings_says_where_two_runs_part(tmp_path, capsys):
    for name, speed in (("a", 0.3), ("b", 0.3), ("c", 0.3 + 1e-9)):
        _short_run(tmp_path / f"{name}.mcap", speed)
    assert diff_recordings(tmp_path / "a.mcap", tmp_path / "b.mcap").ok
    report = diff_recordings(tmp_path / "a.mcap", tmp_path / "c.mcap")
    assert not report.ok
    vel = next(s for s in report.streams if s.name == "commands/velocities")
    assert vel.departures >= 1 and "RElbowYaw" in vel.first_departure
    joints = next(s for s in report.streams if s.name == "sensors/joints")
    assert joints.departures >= 1  # the commanded speed moved the simulated joint differently
    assert main(["diff", str(tmp_path / "a.mcap"), str(tmp_path / "c.mcap")]) == 1
    assert "DEPARTS" in capsys.readouterr().out


def test_diff_refuses_files_of_two_kinds(tmp_path, capsys):
    _short_run(tmp_path / "a.mcap", 0.1)
    (tmp_path / "r.json").write_text("{}")
    assert main(["diff", str(tmp_path / "a.mcap"), str(tmp_path / "r.json")]) == 2
    assert main(["diff", str(tmp_path / "missing.json"), str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "not one of each" in err and "not found" in err
