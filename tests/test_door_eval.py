"""``romeo eval door`` as a batch: its JSON, its failing specs, its report, and a door it cannot set up."""

from __future__ import annotations

import argparse
import json
import math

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
