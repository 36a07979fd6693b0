"""The NAOqi side's logic without a server: the ``naoqi://`` backend's velocity emulation, and the stub's
motion layer over an in-process kinematic world stepped by hand.

These are the two places where the safety of a NAOqi robot is decided (how far
a lost client's arm can go; what the robot does with a command it should not
obey), so they are checked here cycle by cycle, where a failure points at one
function rather than at a server round trip.
"""

from __future__ import annotations

import math
import threading

import pytest
from romeo_backend_naoqi.motion import MotionLayer
from romeo_backend_naoqi.velocity import MIN_BAND, VelocityEmulator
from romeo_backend_naoqi.world import KinematicWorld

from romeo_sdk.errors import CommandError
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile

DT = 0.01  # s, the cycle these tests step the motion layer by (the profile's is the same)
JOINT = "RElbowRoll"  # a revolute arm joint with a wide range, far from its limits at rest


@pytest.fixture
def ml(profile: RobotProfile, model: KinematicModel) -> MotionLayer:
    """A fresh motion layer over a fresh kinematic world (no threads: the test calls ``step``)."""
    m = MotionLayer(KinematicWorld(profile, model), profile.naoqi)
    m.start()
    return m


def run(ml: MotionLayer, seconds: float) -> None:
    for _ in range(round(seconds / DT)):
        ml.step(DT)


# ===================================================================== VelocityEmulator
VMAX = {"a": 2.0, "b": 4.0}
HORIZON = 0.1  # s: no target further than |v| HORIZON from its joint
LEAD = 0.02  # s: how far ahead of its reference a target runs (the backend's two robot cycles)


def emulator() -> VelocityEmulator:
    return VelocityEmulator(VMAX, horizon=HORIZON, lead=LEAD)


def by_joint(setpoints: list[tuple[str, float, float]]) -> dict[str, tuple[float, float]]:
    """``{joint: (target, fraction)}``; each joint at most once per refresh."""
    out = {n: (t, f) for n, t, f in setpoints}
    assert len(out) == len(setpoints), setpoints
    return out


def test_targets_stay_within_horizon_of_a_blocked_joint() -> None:
    """A joint that does not follow (blocked, or a robot that stalls) must not build up a lead: however long
    the client keeps commanding, its target is never more than ``|v| horizon`` from where the joint is."""
    ve = emulator()
    sensors = {"a": 0.3, "b": -0.2}
    v = {"a": 0.8, "b": -1.5}
    ve.command(0.0, list(v), list(v.values()), sensors)
    worst = dict.fromkeys(v, 0.0)
    for k in range(1, 200):  # 2 s of refreshes while the joints do not move at all
        ve.advance(k * 0.01, sensors)
        sp = by_joint(ve.setpoints())
        assert set(sp) == set(v)
        for n, (target, _) in sp.items():
            worst[n] = max(worst[n], abs(target - sensors[n]))
    for n in v:
        assert worst[n] <= abs(v[n]) * HORIZON + 1e-12, n
        assert worst[n] > 0.5 * abs(v[n]) * HORIZON, n  # the band is used, not collapsed to nothing


def test_targets_lead_a_following_joint_in_the_commanded_direction() -> None:
    """A joint that follows its reference gets targets ahead of it, on the side of its velocity."""
    ve = emulator()
    q = {"a": 0.0, "b": 0.0}
    v = {"a": 0.5, "b": -1.0}
    ve.command(0.0, list(v), list(v.values()), q)
    for k in range(1, 50):
        t = k * 0.01
        q = {n: v[n] * t for n in v}  # the joints follow exactly
        ve.advance(t, q)
        for n, (target, _) in by_joint(ve.setpoints()).items():
            assert math.copysign(1.0, target - q[n]) == math.copysign(1.0, v[n]), (n, t)
            assert abs(target - q[n]) <= max(abs(v[n]) * HORIZON, MIN_BAND) + 1e-12


def test_a_late_app_finds_the_joint_waiting_not_run_on() -> None:
    """Between two refreshes far apart (an app that computed for long), the reference moves on by
    ``lead`` at most: the arm has waited where the app left it, and the next target is near the joint."""
    ve = emulator()
    q = {"a": 0.0}
    ve.command(0.0, ["a"], [1.0], q)
    ve.setpoints()
    ve.advance(0.5, q)  # half a second without a refresh; the joint went its lead, then waited
    q = {"a": 1.0 * LEAD}
    ve.advance(0.5, q)
    (name, target, _), = ve.setpoints()
    assert name == "a"
    assert 0.0 < target - q["a"] <= 1.0 * LEAD + 1e-12  # one lead ahead of where it waits, not 0.5 rad


def test_a_stopped_joint_gets_one_hold_setpoint_then_nothing() -> None:
    ve = emulator()
    sensors = {"a": 0.1, "b": 0.2}
    ve.command(0.0, ["a", "b"], [0.5, 0.5], sensors)
    assert set(by_joint(ve.setpoints())) == {"a", "b"}
    ve.command(0.05, ["a"], [0.0], sensors)  # "a" stops, "b" keeps going
    sp = by_joint(ve.setpoints())
    assert set(sp) == {"a", "b"}
    hold, _ = sp["a"]
    assert abs(hold - sensors["a"]) <= 0.5 * HORIZON + 1e-12
    for k in range(3):  # later refreshes are for "b" only
        ve.advance(0.06 + 0.01 * k, sensors)
        assert set(by_joint(ve.setpoints())) == {"b"}
    ve.command(0.1, ["b"], [0.0], sensors)
    sp = by_joint(ve.setpoints())
    assert set(sp) == {"b"} and 0.0 < sp["b"][1] <= 1.0
    assert not ve.moving
    assert ve.setpoints() == []  # nothing moves: nothing to send
    ve.command(0.2, ["a", "b"], [0.0, 0.0], sensors)  # stopping what is already stopped sends nothing
    assert ve.setpoints() == []


@pytest.mark.parametrize("v", [{"a": 0.1}, {"a": 0.1, "b": 3.0}, {"a": -1.9, "b": 0.4}, {"a": 1e-6},
                               {"a": 50.0}, {"a": 1.0, "b": -40.0}])
def test_fraction_covers_each_joints_share_and_is_at_most_one(v: dict[str, float]) -> None:
    """Every joint must be able to run at its commanded speed (fraction x vmax >= |v| where the joint
    can), and NAOqi takes no fraction outside (0, 1]."""
    ve = emulator()
    ve.command(0.0, list(v), list(v.values()), dict.fromkeys(VMAX, 0.0))
    sp = by_joint(ve.setpoints())
    assert set(sp) == set(v)
    for n, (_, fraction) in sp.items():
        share = abs(v[n]) / VMAX[n]
        assert 0.0 < fraction <= 1.0, n
        assert fraction >= min(share, 1.0) - 1e-12, n


def _drive(ml: MotionLayer, ve: VelocityEmulator, t: float) -> None:
    """One refresh of the ``naoqi://`` backend's loop: integrate, send the setpoints, one robot cycle."""
    ve.advance(t, ml.sensors)
    for n, target, fraction in ve.setpoints():
        ml.set_angles(n, target, fraction)
    ml.step(DT)


def test_emulated_velocity_on_the_motion_layer_runs_at_rate_and_a_lost_client_stops_within_the_horizon(
        ml: MotionLayer) -> None:
    """The emulator against NAOqi's semantics (the stub's motion layer): the joint runs at the commanded
    rate; when the refreshes stop (a lost client), it goes at most ``|v| lead`` further, then stops."""
    v = 0.5
    ve = VelocityEmulator({JOINT: ml.joints[JOINT].velocity}, horizon=HORIZON, lead=LEAD)
    q0 = ml.sensors[JOINT]
    ve.command(0.0, [JOINT], [v], ml.sensors)
    t = 0.0
    for _ in range(10):  # up to speed
        t += DT
        _drive(ml, ve, t)
    q1, t1 = ml.sensors[JOINT], t
    for _ in range(30):
        t += DT
        _drive(ml, ve, t)
    rate = (ml.sensors[JOINT] - q1) / (t - t1)
    assert rate == pytest.approx(v, rel=0.05)
    lost_at = ml.sensors[JOINT]
    run(ml, 1.0)  # no refresh any more: at most |v| lead to go (and never more than |v| horizon)
    assert 0.0 <= ml.sensors[JOINT] - lost_at <= v * min(LEAD, HORIZON) + 1e-9
    assert ml.sensors[JOINT] > q0
    q = ml.sensors[JOINT]
    run(ml, 0.2)
    assert ml.sensors[JOINT] == q  # stopped


# ========================================================================= MotionLayer
def test_set_angles_moves_at_the_fraction_of_vmax_and_stops_at_the_target(ml: MotionLayer) -> None:
    j = ml.joints[JOINT]
    q0 = ml.sensors[JOINT]
    target = q0 + 0.4 if q0 + 0.4 < j.upper else q0 - 0.4
    sign = math.copysign(1.0, target - q0)
    fraction = 0.2
    speed = fraction * j.velocity
    ml.set_angles(JOINT, target, fraction)
    steps = 10
    run(ml, steps * DT)
    assert ml.sensors[JOINT] - q0 == pytest.approx(sign * speed * steps * DT, rel=1e-6)
    needed = abs(target - q0) / speed
    run(ml, needed + 0.2)
    assert ml.sensors[JOINT] == pytest.approx(target, abs=1e-9)  # reached, not overshot
    run(ml, 0.2)
    assert ml.sensors[JOINT] == pytest.approx(target, abs=1e-9)  # and held there
    assert ml.settled([JOINT])


def test_only_the_named_joints_move(ml: MotionLayer) -> None:
    before = dict(ml.sensors)
    ml.set_angles(["RElbowRoll", "NeckYaw"], [before["RElbowRoll"] + 0.1, before["NeckYaw"] - 0.1], 1.0)
    run(ml, 0.2)
    moved = {n for n in before if abs(ml.sensors[n] - before[n]) > 1e-12}
    assert moved == {"RElbowRoll", "NeckYaw"}


@pytest.mark.parametrize("joint", ["RElbowRoll", "RShoulderPitch", "TrunkYaw", "NeckYaw", "RHand"])
@pytest.mark.parametrize("side", [-1, 1])
def test_targets_clip_to_the_urdf_limits(ml: MotionLayer, model: KinematicModel, joint: str, side: int) -> None:
    urdf = model.joints[joint]
    limit = urdf.upper if side > 0 else urdf.lower
    ml.set_angles(joint, limit + side * 3.0, 1.0)
    assert ml.targets[joint] == pytest.approx(limit)
    run(ml, (urdf.upper - urdf.lower) / ml.joints[joint].velocity + 0.1)
    assert ml.sensors[joint] == pytest.approx(limit, abs=1e-9)
    # relative commands (changeAngles) clip too
    ml.set_angles(joint, side * 3.0, 1.0, relative=True)
    run(ml, 0.1)
    assert ml.sensors[joint] == pytest.approx(limit, abs=1e-9)


def test_stiffness_zero_blocks_motion_and_one_restores_it(ml: MotionLayer) -> None:
    q0 = ml.sensors[JOINT]
    ml.set_stiffness(JOINT, 0.0)
    ml.set_angles(JOINT, q0 + 0.3, 1.0)
    run(ml, 0.3)
    assert ml.sensors[JOINT] == q0
    ml.interpolate(JOINT, [q0 + 0.3], [0.2], True)  # nor does an interpolation move a limp joint
    run(ml, 0.3)
    assert ml.sensors[JOINT] == q0
    ml.set_stiffness(JOINT, 1.0)  # a limp joint's target became where it is: stiffening does not jump
    for _ in range(10):
        ml.step(DT)
        assert ml.sensors[JOINT] == q0  # not even for one cycle (a stale interpolation must not revive)
    ml.set_angles(JOINT, q0 + 0.3, 1.0)
    run(ml, 0.3)
    assert ml.sensors[JOINT] == pytest.approx(q0 + 0.3)


def test_angle_interpolation_reaches_its_keyframes_at_their_times(ml: MotionLayer) -> None:
    q0 = ml.sensors[JOINT]
    keys = [q0 + 0.3, q0 - 0.2, q0 + 0.1]
    times = [0.5, 1.2, 1.6]  # every segment well under the joint's velocity limit
    end = ml.interpolate(JOINT, keys, times, True)
    assert end == pytest.approx(ml.time + times[-1])
    seen: dict[float, float] = {}
    steps = round(times[-1] / DT)
    for k in range(1, steps + 1):
        ml.step(DT)
        for t in times:
            if abs(k * DT - t) < DT / 2:
                seen[t] = ml.sensors[JOINT]
        if k * DT < times[0] - DT / 2:  # on the way to the first keyframe: linear in time
            assert ml.sensors[JOINT] == pytest.approx(q0 + 0.3 * k * DT / times[0], abs=1e-9)
    for t, key in zip(times, keys, strict=True):
        assert seen[t] == pytest.approx(key, abs=1e-6), t
    assert JOINT not in ml.tracks and ml.settled([JOINT])
    run(ml, 0.2)
    assert ml.sensors[JOINT] == pytest.approx(keys[-1], abs=1e-9)


def test_relative_interpolation_and_velocity_cap(ml: MotionLayer) -> None:
    """Relative keyframes add to where the joint is; a keyframe asked too soon is reached late, never
    faster than the velocity limit."""
    j = ml.joints[JOINT]
    q0 = ml.sensors[JOINT]
    ml.interpolate(JOINT, [-1.0], [0.05], False)  # 1 rad in 50 ms: 20 rad/s, far over the limit
    prev = q0
    for _ in range(round(1.0 / DT)):
        ml.step(DT)
        assert abs(ml.sensors[JOINT] - prev) <= j.velocity * DT + 1e-9
        prev = ml.sensors[JOINT]
    assert ml.sensors[JOINT] == pytest.approx(j.clip(q0 - 1.0), abs=1e-9)


def test_stop_ends_motion_and_releases_blocking_calls(ml: MotionLayer) -> None:
    q0 = ml.sensors[JOINT]
    ml.set_angles(JOINT, q0 + 1.0, 0.1)
    ml.interpolate("NeckYaw", [0.5], [2.0], True)
    run(ml, 0.2)
    assert ml.sensors[JOINT] != q0
    result: list[bool] = []
    waiter = threading.Thread(target=lambda: result.append(ml.wait_until(lambda: False, ml.time + 60.0)))
    waiter.start()
    # the waiter must be waiting before the stop: bounded, it checks every 0.5 s or on notify
    for _ in range(100):
        if ml.lock._waiters:  # type: ignore[attr-defined]
            break
        threading.Event().wait(0.005)
    ml.stop()
    waiter.join(timeout=5)
    assert not waiter.is_alive() and result == [False]
    stopped = dict(ml.sensors)
    run(ml, 0.5)
    assert ml.sensors[JOINT] == stopped[JOINT]
    assert ml.sensors["NeckYaw"] == stopped["NeckYaw"]
    assert not ml.tracks and ml.settled(list(ml.joints))


@pytest.mark.parametrize("call", [
    ("set_angles", (JOINT, "0.3", 0.5)),
    ("set_angles", (JOINT, math.nan, 0.5)),
    ("set_angles", (JOINT, math.inf, 0.5)),
    ("set_angles", (JOINT, True, 0.5)),
    ("set_angles", ("NoSuchJoint", 0.3, 0.5)),
    ("set_angles", ("RLeg", [0.0] * 6, 0.5)),  # a NAOqi chain name this robot does not serve
    ("set_angles", ([JOINT, 3], [0.1, 0.1], 0.5)),
    ("set_angles", ([], [], 0.5)),
    ("set_angles", (JOINT, 0.3, 0.0)),
    ("set_angles", (JOINT, 0.3, 2.0)),
    ("set_angles", (JOINT, 0.3, math.nan)),
    ("set_angles", (JOINT, 0.3, "fast")),
    ("set_angles", ("RArm", [0.1, 0.2], 0.5)),
    ("set_angles", ([JOINT, "NeckYaw"], [0.1, 0.2, 0.3], 0.5)),
    ("interpolate", (JOINT, [0.1, 0.2], [0.5], True)),
    ("interpolate", (JOINT, [0.1, 0.2], [0.5, 0.4], True)),
    ("interpolate", (JOINT, [0.1], [0.0], True)),
    ("interpolate", (JOINT, [math.nan], [0.5], True)),
    ("interpolate", (JOINT, [0.1], [0.5], 1)),
    ("interpolate", ("NoSuchChain", [0.1], [0.5], True)),
    ("set_stiffness", (JOINT, "limp")),
    ("set_stiffness", ("RArm", [1.0, 0.0])),
])
def test_bad_input_is_a_command_error_and_changes_nothing(ml: MotionLayer, call: tuple[str, tuple]) -> None:
    method, args = call
    run(ml, 0.05)
    before = (dict(ml.targets), dict(ml.speeds), dict(ml.stiffness), dict(ml.tracks))
    with pytest.raises(CommandError):
        getattr(ml, method)(*args)
    assert (dict(ml.targets), dict(ml.speeds), dict(ml.stiffness), dict(ml.tracks)) == before
    q = dict(ml.sensors)
    run(ml, 0.1)
    assert ml.sensors == q


def test_names_resolve_as_naoqi_does(ml: MotionLayer, profile: RobotProfile) -> None:
    """A joint, a chain, "Body", or a list mixing them; chains are the profile's ``[naoqi.chains]``."""
    assert ml.resolve("Body") == list(ml.joints)
    for chain, joints in profile.naoqi.chains.items():
        assert ml.resolve(chain) == [n for n in joints if n in ml.joints]
    assert ml.resolve(["Head", JOINT]) == [*ml.resolve("Head"), JOINT]


@pytest.mark.parametrize("query,latency", [("", 0.03), ("?latency=0.05", 0.05), ("?latency=0", 0.0)])
def test_the_backend_declares_the_profiles_latency_or_the_uris(query: str, latency: float) -> None:
    from romeo_backend_naoqi.backend import NaoqiHardware

    from romeo_sdk.hardware import BackendOptions
    from romeo_sdk.profiles.profile import load_profile
    from romeo_sdk.registry import parse_uri

    prof = load_profile("romeo")
    opts = BackendOptions(profile=prof, model=KinematicModel(prof))
    assert NaoqiHardware(parse_uri("naoqi://127.0.0.1:9559" + query), opts).command_latency == latency
    for bad in ("abc", "-0.01", "1", "nan"):
        with pytest.raises(CommandError, match="latency"):
            NaoqiHardware(parse_uri(f"naoqi://127.0.0.1:9559?latency={bad}"), opts)
