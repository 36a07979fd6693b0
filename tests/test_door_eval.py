"""``romeo eval door`` as a batch: its JSON, its failing specs, its report, and a door it cannot set up."""

from __future__ import annotations

import argparse
import json
import math
import re
from types import SimpleNamespace

import pytest

from apps.door_opening.tools import eval_door as door_eval
from romeo_sdk.errors import DoorSpecError
from romeo_sdk.world.door_spec import DoorSpec


def test_a_door_refused_at_setup_is_a_failed_row_and_the_batch_goes_on(tmp_path, monkeypatch):
    real = door_eval.door_for

    def door_for(seed, index, mesh_dirs):
        if index == 1:
            raise DoorSpecError("the robot cannot stand clear of this door's swing")
        return real(seed, index, mesh_dirs)

    monkeypatch.setattr(door_eval, "door_for", door_for)
    out = tmp_path / "eval.json"
    args = argparse.Namespace(doors=2, seed=0, workers=1, mode="ours", close=False, handles=None, json=str(out))
    monkeypatch.setenv("ROMEO_HANDLES", str(tmp_path / "none"))  # procedural handles only
    assert door_eval.run(args) == 0
    res = json.loads(out.read_text())
    rows = {r["index"]: r for r in res["episodes"]}
    assert rows[1]["failed_phase"] == "setup" and not rows[1]["success"]
    assert "stand clear" in rows[1]["failure_reason"]
    assert res["ours"]["setup_failures"] == 1
    assert res["success_rate"] == (1.0 if rows[0]["success"] else 0.0) / 2
    # the time medians are over the episode that ran
    assert math.isclose(res["episode_sim_time_s_median"], rows[0]["sim_time_s"])
    assert math.isclose(res["episode_wall_s_median"], rows[0]["wall_time_s"])
    failing = {f["index"]: f for f in res["failing_doors"]}
    assert failing[1]["phase"] == "setup"
    assert DoorSpec.load(failing[1]["spec"]).seed == rows[1]["door_seed"]  # as drawn, to look at
    assert out.with_suffix(".png").stat().st_size > 10_000


def _cheap_episodes(monkeypatch, calls: list[int], die_at: int | None = None, jobs: list | None = None):
    """Episodes that take no simulator: every door refused at setup (a real row), counted (and their
    ``jobs`` kept); the ``die_at``-th call is a kill (KeyboardInterrupt) mid-batch."""
    jobs = [] if jobs is None else jobs

    def episode(job):
        calls.append(job[1])
        if die_at is not None and len(calls) == die_at:
            raise KeyboardInterrupt
        jobs.append(job)
        return door_eval._setup_failed(*job[:5], DoorSpecError(f"door {job[1]} refused"))

    monkeypatch.setattr(door_eval, "_episode", episode)


def _args(tmp_path, **kw) -> argparse.Namespace:
    base = dict(doors=5, seed=3, workers=1, mode="ours", close=True, handles=None,
                json=str(tmp_path / "eval.json"), resume=False)
    return argparse.Namespace(**{**base, **kw})


def test_a_killed_evaluation_resumes_where_it_stopped_and_gives_the_same_result(tmp_path, monkeypatch):
    monkeypatch.setenv("ROMEO_HANDLES", str(tmp_path / "none"))
    clean: list[int] = []
    _cheap_episodes(monkeypatch, clean)
    assert door_eval.run(_args(tmp_path, json=str(tmp_path / "clean.json"))) == 0
    assert not (tmp_path / "clean.episodes.jsonl").exists()  # a finished evaluation leaves no journal

    killed: list[int] = []
    _cheap_episodes(monkeypatch, killed, die_at=4)
    try:
        door_eval.run(_args(tmp_path))
    except KeyboardInterrupt:
        pass
    journal = tmp_path / "eval.episodes.jsonl"
    assert len(journal.read_text().splitlines()) == 1 + 3  # the header and the three episodes that ended
    with journal.open("a") as f:
        f.write('{"index": 3, "mo')  # the line the kill cut short

    resumed: list[int] = []
    _cheap_episodes(monkeypatch, resumed)
    assert door_eval.run(_args(tmp_path, resume=True)) == 0
    assert resumed == [3, 4]  # only what the journal lacks
    a = json.loads((tmp_path / "clean.json").read_text())
    b = json.loads((tmp_path / "eval.json").read_text())
    assert a["episodes"] == b["episodes"] and a["success_rate"] == b["success_rate"]


def test_resume_refuses_the_journal_of_another_evaluation(tmp_path, monkeypatch):
    import pytest

    monkeypatch.setenv("ROMEO_HANDLES", str(tmp_path / "none"))
    calls: list[int] = []
    _cheap_episodes(monkeypatch, calls, die_at=2)
    try:
        door_eval.run(_args(tmp_path, seed=3))
    except KeyboardInterrupt:
        pass
    with pytest.raises(door_eval.RomeoError, match="journal of another evaluation"):
        door_eval.run(_args(tmp_path, seed=4, resume=True))


def _pid(job: int) -> int:
    import os

    return os.getpid()


def test_a_worker_process_is_replaced_after_its_share_of_episodes(monkeypatch):
    """A long evaluation's memory stays bounded: no worker runs more than ``EPISODES_PER_WORKER``."""
    from collections import Counter

    monkeypatch.setattr(door_eval, "EPISODES_PER_WORKER", 2)
    runs = Counter(door_eval._episodes(list(range(6)), 2, run=_pid))
    assert sum(runs.values()) == 6 and len(runs) >= 3 and max(runs.values()) <= 2, runs


def test_settings_reach_every_episode_and_a_typo_is_refused_before_any_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ROMEO_HANDLES", str(tmp_path / "none"))
    calls: list[int] = []
    _cheap_episodes(monkeypatch, calls)
    with pytest.raises(door_eval.RomeoError, match="pull"):
        door_eval.run(_args(tmp_path, set=["pull.sped=0.2"]))
    assert calls == [] and not (tmp_path / "eval.episodes.jsonl").exists()

    jobs: list = []
    _cheap_episodes(monkeypatch, calls, jobs=jobs)
    assert door_eval.run(_args(tmp_path, set=["pull.speed=0.2"])) == 0
    assert [j[5] for j in jobs] == [{"pull.speed": 0.2}] * 5
    assert json.loads((tmp_path / "eval.json").read_text())["overrides"] == {"pull.speed": 0.2}
    assert "--set pull.speed=0.2" in capsys.readouterr().out  # how to replay a failing door with it


def test_the_backend_option_reaches_every_episode_and_a_backend_without_ground_truth_is_refused(
        tmp_path, monkeypatch):
    monkeypatch.setenv("ROMEO_HANDLES", str(tmp_path / "none"))
    calls: list[int] = []
    _cheap_episodes(monkeypatch, calls)
    for bad, why in (("replay:run.mcap", "judges doors from the simulator's ground truth"),
                     ("pybullet?renderer=vulkan", "renderer 'vulkan' unknown")):
        with pytest.raises(door_eval.RomeoError, match=re.escape(why)):
            door_eval.run(_args(tmp_path, backend=bad))
    assert calls == []
    jobs: list = []
    _cheap_episodes(monkeypatch, calls, jobs=jobs)
    assert door_eval.run(_args(tmp_path, doors=2, backend="pybullet?noise=0")) == 0
    assert [j[6] for j in jobs] == ["pybullet?noise=0"] * 2
    assert json.loads((tmp_path / "eval.json").read_text())["backend"] == "pybullet?noise=0"


def test_an_episode_runs_the_app_with_the_settings_it_was_given(monkeypatch):
    seen = {}

    class App:
        def __init__(self, robot, config, on_phase):
            seen["speed"] = config.pull.speed

    monkeypatch.setattr("apps.door_opening.app.DoorOpeningApp", App)
    door_eval._app(SimpleNamespace(profile=SimpleNamespace(name="romeo")), "ours", None, {"pull.speed": 0.123},
                   gt=None)
    assert seen["speed"] == 0.123
