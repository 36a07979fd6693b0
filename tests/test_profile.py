"""The robot profile: its arms as data, and the claims the profile's comments make about them."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from romeo_sdk.control.ik import KinematicIK
from romeo_sdk.errors import ProfileError
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles import load_profile
from romeo_sdk.profiles.profile import PROFILE_DIR, parse_profile

PROFILE = load_profile("romeo")
M = np.diag([1.0, -1.0, 1.0])  # the mirror in the sagittal plane (base y is the robot's left)
SIGNS = np.array([1, -1, -1, -1, -1, -1, 1])  # left joint = sign * right joint, as the profile says


def _toml() -> dict:
    return tomllib.loads((PROFILE_DIR / "romeo.toml").read_text())


def test_the_left_arm_is_the_right_arm_mirrored_with_the_tip_frames_z_reversed():
    right, left = PROFILE.arms["right_arm"], PROFILE.arms["left_arm"]
    assert (right.side, left.side) == ("right", "left")
    model = KinematicModel(PROFILE)
    ik = KinematicIK(model, margin=0.0)
    lo_r, hi_r, _ = model.limits(right.joints)
    lo_l, hi_l, _ = model.limits(left.joints)
    mirrored = np.sort(np.stack([SIGNS * lo_r, SIGNS * hi_r]), axis=0)
    assert np.allclose(mirrored, [lo_l, hi_l])  # the limits mirror too
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(lo_r, hi_r)
        ik.set(dict(zip(right.joints, q, strict=True)))
        ik.set(dict(zip(left.joints, SIGNS * q, strict=True)))
        for a, b in ((right.wrist_frame, left.wrist_frame), (right.tip_frame, left.tip_frame)):
            assert np.allclose(M @ ik.T_base(a)[:3, 3], ik.T_base(b)[:3, 3], atol=1e-9)
        R_r, R_l = ik.T_base(right.tip_frame)[:3, :3], ik.T_base(left.tip_frame)[:3, :3]
        # x (along the fingers) and y (out of the palm) mirror; z (across the fingers) reverses
        assert np.allclose(M @ R_r[:, :2], R_l[:, :2], atol=1e-9)
        assert np.allclose(-(M @ R_r[:, 2]), R_l[:, 2], atol=1e-9)


def test_the_left_hands_data_is_the_right_hands_with_z_negated_and_its_postures_mirror_the_right_ones():
    r, left = PROFILE.grippers["right_hand"], PROFILE.grippers["left_hand"]
    Z = np.array([1.0, 1.0, -1.0])
    assert np.allclose(np.asarray(r.grasp_region_center) * Z, left.grasp_region_center)
    assert sorted(map(tuple, np.asarray(r.preshape_points) * Z)) == sorted(map(tuple, left.preshape_points))
    lo, hi = np.asarray(r.fist_box) * Z
    assert np.allclose(np.minimum(lo, hi), left.fist_box[0]) and np.allclose(np.maximum(lo, hi), left.fist_box[1])
    arm_r, arm_l = PROFILE.arms["right_arm"], PROFILE.arms["left_arm"]
    for role in ("ready",):
        pr, pl = PROFILE.postures[arm_r.posture_name(role)], PROFILE.postures[arm_l.posture_name(role)]
        for jr, jl, s in zip(arm_r.joints, arm_l.joints, SIGNS, strict=True):
            assert (jr in pr) == (jl in pl), (role, jr)
            if jr in pr:
                assert pl[jl] == pytest.approx(s * pr[jr]), (role, jl)


def test_each_arm_keeps_its_own_links_clear_and_the_judge_checks_both():
    pairs = set(PROFILE.self_collision_pairs())
    for arm in PROFILE.arms.values():
        assert arm.self_collision_links and not set(arm.self_collision_links) & set(arm.self_collision_against)
        assert {(a, b) for a in arm.self_collision_links for b in arm.self_collision_against} <= pairs
    assert ("l_wrist", "r_wrist") in pairs and ("r_wrist", "l_wrist") in pairs
    assert PROFILE.hand_of("left_arm") == "left_hand" and PROFILE.hand_of("right_arm") == "right_hand"


@pytest.mark.parametrize("key, value, message", [
    ("hand", "third_hand", r"arms\.left_arm\.hand names no gripper 'third_hand'"),
    ("marker", "nowhere", r"arms\.left_arm\.marker names no marker 'nowhere'"),
    ("postures", {"ready": "ready_nowhere"}, r"arms\.left_arm\.postures .* ready_nowhere"),
    ("side", "middle", r"arms\.left_arm\.side must be left\|right"),
])
def test_an_arm_naming_what_the_profile_lacks_is_refused_by_name(key, value, message):
    data = _toml()
    data["arms"]["left_arm"][key] = value
    with pytest.raises(ProfileError, match=message):
        parse_profile(data, "romeo.toml")


def test_a_one_arm_profile_may_keep_its_self_collision_lists_under_whole_body():
    data = _toml()
    arm = data["arms"].pop("right_arm")
    del data["arms"]["left_arm"]
    data["whole_body"]["self_collision_links"] = arm.pop("self_collision_links")
    data["whole_body"]["self_collision_against"] = arm.pop("self_collision_against")
    data["arms"]["arm"] = arm
    p = parse_profile(data)
    assert p.arms["arm"].self_collision_links == PROFILE.arms["right_arm"].self_collision_links
    assert set(p.self_collision_pairs()) < set(PROFILE.self_collision_pairs())
