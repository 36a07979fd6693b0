"""The door app's configuration: by phase, by robot, overridable by name, and nothing unknown taken."""

from __future__ import annotations

import json
import math
from dataclasses import fields

import numpy as np
import pytest

from apps.door_opening.config import ROBOT, SECTIONS, DoorAppConfig
from romeo_sdk.errors import RomeoError
from romeo_sdk.profiles.profile import load_profile

ROMEO = DoorAppConfig.for_robot("romeo")
SIGNS = (1, -1, -1, -1, -1, -1, 1)  # the left arm's joints are the right's at (q1, -q2, ..., -q6, q7)


def test_romeos_file_gives_every_value_that_is_the_robots():
    robot_fields = [(s, f.name) for s in SECTIONS for f in fields(getattr(DoorAppConfig(), s)) if f.default is ROBOT]
    assert len(robot_fields) >= 20
    for s, name in robot_fields:
        assert getattr(getattr(ROMEO, s), name) is not None, f"{s}.{name}"
    with pytest.raises(RomeoError, match=r"lacks .*plan\.tilts"):
        DoorAppConfig().checked()


def test_degrees_in_the_file_are_radians_in_the_configuration():
    assert ROMEO.grasp.palm_tilt == 45 * math.pi / 180
    assert ROMEO.plan.tilts[0] == -15 * math.pi / 180 and ROMEO.press.yaws[1] == 15 * math.pi / 180


def test_a_robot_without_a_file_is_told_where_to_write_one():
    with pytest.raises(RomeoError, match=r"no configuration for robot 'pepper'.*robots/pepper\.toml"):
        DoorAppConfig.for_robot("pepper")


@pytest.mark.parametrize("key, value, message", [
    ("pull.speedd", 0.3, "'pull' has no parameter 'speedd'"),
    ("pul.speed", 0.3, "no parameter 'pul.speed'"),
    ("pull.speed", "fast", "is a number"),
    ("plan.tilts", 0.2, "is a list"),
    ("perception.plane_treshold", 0.01, "localizer has no parameter 'plane_treshold'"),
    ("postures", {"right_arm": {"look_door": {"NeckYaw": "left"}}}, "joint angles in rad"),
])
def test_an_unknown_or_ill_typed_override_is_refused_by_name(key, value, message):
    with pytest.raises(RomeoError, match=message):
        ROMEO.with_overrides({key: value})


def test_overrides_by_dotted_name_by_section_and_in_degrees_change_only_what_they_name():
    a = ROMEO.with_overrides({"pull.speed": 0.3, "turn": {"angle_deg": 40}, "perception.plane_threshold": 0.012})
    assert a.pull.speed == 0.3 and a.turn.angle == 40 * math.pi / 180
    assert a.perception == {"plane_threshold": 0.012}
    assert ROMEO.pull.speed == 0.22 and ROMEO.perception == {}  # the original is untouched
    changed, original = json.loads(a.to_json()), json.loads(ROMEO.to_json())
    for d in (changed, original):
        d["pull"].pop("speed")
        d["turn"].pop("angle")
        d.pop("perception")
    assert changed == original


def test_a_configuration_survives_its_json_round_trip_exactly():
    back = DoorAppConfig.from_json(ROMEO.to_json())
    assert back == ROMEO
    assert isinstance(back.press.points[0], tuple) and isinstance(back.plan.tilts, tuple)


def test_a_recording_from_before_the_sections_replays_with_the_same_numbers():
    flat = {"head_settle_s": 1.5, "plan_tilts": list(ROMEO.plan.tilts), "pull_speed": ROMEO.pull.speed,
            "perception": {}, "arm": None}
    back = DoorAppConfig.from_json(json.dumps(flat))
    assert back == ROMEO
    with pytest.raises(RomeoError, match="'pull_sped'"):
        DoorAppConfig.from_json(json.dumps({"pull_sped": 0.2}))


def test_the_left_arms_postures_mirror_the_right_ones():
    prof = load_profile("romeo")
    right, left = prof.arms["right_arm"], prof.arms["left_arm"]
    for role in ("ready_elbow_out",):
        pr, pl = ROMEO.postures["right_arm"][role], ROMEO.postures["left_arm"][role]
        for jr, jl, s in zip(right.joints, left.joints, SIGNS, strict=True):
            assert (jr in pr) == (jl in pl), (role, jr)
            if jr in pr:
                assert pl[jl] == pytest.approx(s * pr[jr]), (role, jl)
    look_r, look_l = ROMEO.postures["right_arm"]["look_door"], ROMEO.postures["left_arm"]["look_door"]
    assert look_l["NeckYaw"] == -look_r["NeckYaw"] and look_l["NeckPitch"] == look_r["NeckPitch"]
    assert np.all(np.isfinite(list(look_r.values())))
