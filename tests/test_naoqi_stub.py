"""``romeo naoqi-stub`` as a user's existing NAOqi script sees it: nothing but ``qi`` on the client side.

One stub (the kinematic world) serves the whole module. It is a real-time
server, so the tests wait real time, always in bounded polling loops. What is
checked is what a NAOqi 2.x script relies on (../shared/NOTES.md section 4):
service names, the shapes of answers, ALMemory's joint keys, clipping and
stiffness, camera buffers, errors that come back as the client's
``RuntimeError`` without taking the server down, and the robot's side of
safety: a client killed mid-motion leaves the joint stopped.

The expected values of the NAOqi API (resolutions, colour spaces, key names)
are written out here from the API's documentation, not imported from the
stub's own constants, so that a drift in those constants is caught.
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import qi
from romeo_backend_naoqi.launch import StubProcess
from romeo_backend_naoqi.world import KinematicWorld

from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile

pytestmark = pytest.mark.xdist_group("naoqi_stub")  # one worker, so one stub for the whole module

JOINT = "RElbowRoll"
SERVICES = ("ALMotion", "ALVideoDevice", "ALMemory", "ALRobotPosture")
SENSOR_KEY = "Device/SubDeviceList/{}/Position/Sensor/Value"
ACTUATOR_KEY = "Device/SubDeviceList/{}/Position/Actuator/Value"
RESOLUTIONS = {0: (160, 120), 1: (320, 240), 2: (640, 480), 3: (1280, 960)}  # kQQVGA .. k4VGA
# colour space -> (layers, bytes per pixel): kRGB, kBGR, kDepth (uint16 mm), kXYZ (3 float32), kDistance
COLOR_SPACES = {11: (3, 3), 13: (3, 3), 17: (2, 2), 19: (3, 12), 21: (2, 2)}
K_RGB, K_BGR, K_DEPTH, K_XYZ, K_DISTANCE = 11, 13, 17, 19, 21
K_QVGA = 1
TOP_CAMERA, DEPTH_CAMERA = 0, 2


@pytest.fixture(scope="module")
def session(stub: StubProcess) -> Iterator[Any]:
    s = qi.Session()
    s.connect(stub.url)
    yield s
    s.close()


@pytest.fixture(scope="module")
def motion(session: Any) -> Any:
    return session.service("ALMotion")


@pytest.fixture(scope="module")
def video(session: Any) -> Any:
    return session.service("ALVideoDevice")


@pytest.fixture(scope="module")
def memory(session: Any) -> Any:
    return session.service("ALMemory")


@pytest.fixture(scope="module")
def posture(session: Any) -> Any:
    return session.service("ALRobotPosture")


def wait_for(pred: Callable[[], bool], timeout: float, period: float = 0.01) -> bool:
    """Poll ``pred`` until it holds or ``timeout`` s of wall time have passed (bounded in count too)."""
    end = time.monotonic() + timeout
    for _ in range(int(timeout / period) + 2):
        if pred():
            return True
        if time.monotonic() > end:
            break
        time.sleep(period)
    return bool(pred())


def angle(motion: Any, joint: str = JOINT) -> float:
    return float(motion.getAngles(joint, True)[0])


def move_and_wait(motion: Any, joint: str, target: float, fraction: float = 1.0, tol: float = 1e-6) -> None:
    motion.setAngles(joint, target, fraction)
    vmax = motion.getLimits(joint)[0][2]
    far = abs(target - angle(motion, joint)) / (fraction * vmax)
    assert wait_for(lambda: abs(angle(motion, joint) - target) <= tol, far + 2.0), (joint, target)


def free_target(motion: Any, joint: str, step: float) -> float:
    """A target ``step`` away from where the joint is, on the side where its range has room."""
    lo, hi = motion.getLimits(joint)[0][:2]
    q = angle(motion, joint)
    target = q + step if q + step < hi - 0.05 else q - step
    assert lo + 0.05 < target < hi - 0.05, (joint, q, step)
    return target


# ------------------------------------------------------------------ services
def test_services_are_served_under_their_naoqi_names(session: Any) -> None:
    names = {s["name"] for s in session.services()}
    assert set(SERVICES) <= names
    for name in SERVICES:
        assert session.service(name) is not None


def test_body_names_are_the_profile_joints_and_chains(motion: Any, profile: RobotProfile,
                                                      model: KinematicModel) -> None:
    body = motion.getBodyNames("Body")
    movable = [n for n, j in model.joints.items() if j.type in ("revolute", "continuous") and j.mimic is None]
    assert sorted(body) == sorted(movable)
    for chain, joints in profile.naoqi.chains.items():
        assert motion.getBodyNames(chain) == list(joints)


# ------------------------------------------------------------------- motion
def test_set_angles_then_get_angles_at_the_commanded_speed(motion: Any) -> None:
    """Non-blocking ``setAngles``; the sensor gets there in about distance / (fraction vmax) of real time."""
    i = motion.getBodyNames("RArm").index(JOINT)
    before = motion.getAngles("RArm", True)
    target, fraction = free_target(motion, JOINT, 0.4), 0.25
    vmax = motion.getLimits(JOINT)[0][2]
    t0 = time.monotonic()
    motion.setAngles(JOINT, target, fraction)
    assert abs(angle(motion) - before[i]) < 0.4  # it returned before the motion ended
    assert wait_for(lambda: abs(motion.getAngles("RArm", True)[i] - target) < 1e-6, 5.0)
    took = time.monotonic() - t0
    planned = 0.4 / (fraction * vmax)
    assert took >= planned - 0.03  # a motion cycle of slack, never faster than commanded
    assert took <= planned + 0.5  # loopback and scheduling noise
    after = motion.getAngles("RArm", True)
    assert [a for k, a in enumerate(after) if k != i] == pytest.approx([b for k, b in enumerate(before) if k != i])
    assert motion.getAngles("RArm", False)[i] == pytest.approx(target)  # the command side agrees


def test_almemory_joint_keys_agree_with_get_angles(motion: Any, memory: Any) -> None:
    body = motion.getBodyNames("Body")
    keys = memory.getDataList("Position/Sensor/Value")
    assert {SENSOR_KEY.format(n) for n in body} <= set(keys)
    # while a joint moves, ALMemory and getAngles are at most a few cycles apart
    target, fraction = free_target(motion, JOINT, 0.3), 0.3
    motion.setAngles(JOINT, target, fraction)
    speed = fraction * motion.getLimits(JOINT)[0][2]
    for _ in range(10):
        a = angle(motion)
        m = memory.getData(SENSOR_KEY.format(JOINT))
        assert abs(m - a) <= speed * 0.05
        time.sleep(0.02)
    assert wait_for(lambda: abs(angle(motion) - target) < 1e-6, 3.0)
    time.sleep(0.05)  # settled: one cycle later, every key equals its joint's reading exactly
    sensed = motion.getAngles("Body", True)
    assert [memory.getData(SENSOR_KEY.format(n)) for n in body] == pytest.approx(sensed, abs=1e-12)
    commanded = motion.getAngles("Body", False)
    assert [memory.getData(ACTUATOR_KEY.format(n)) for n in body] == pytest.approx(commanded, abs=1e-12)


@pytest.mark.parametrize("joint", ["RElbowRoll", "NeckYaw", "RHand"])
def test_targets_clip_to_the_urdf_limits(motion: Any, model: KinematicModel, joint: str) -> None:
    urdf = model.joints[joint]
    start = angle(motion, joint)
    for limit, past in ((urdf.upper, urdf.upper + 2.0), (urdf.lower, urdf.lower - 2.0)):
        motion.setAngles(joint, past, 1.0)
        assert wait_for(lambda lim=limit: abs(angle(motion, joint) - lim) < 1e-6, 3.0), (joint, limit)
        time.sleep(0.05)
        assert angle(motion, joint) == pytest.approx(limit, abs=1e-9)  # stays at the limit, not past it
    motion.changeAngles(joint, -5.0, 1.0)  # relative commands clip too
    time.sleep(0.1)
    assert angle(motion, joint) == pytest.approx(urdf.lower, abs=1e-9)
    move_and_wait(motion, joint, start)  # back where it was (rest() later has less far to go)


def test_stiffness_zero_blocks_motion(motion: Any) -> None:
    q0 = angle(motion)
    target = free_target(motion, JOINT, 0.3)
    motion.setStiffnesses(JOINT, 0.0)
    try:
        assert motion.getStiffnesses(JOINT) == [0.0]
        motion.setAngles(JOINT, target, 1.0)
        time.sleep(0.3)
        assert angle(motion) == pytest.approx(q0, abs=1e-9)
    finally:
        motion.setStiffnesses(JOINT, 1.0)
    assert motion.getStiffnesses(JOINT) == [1.0]
    move_and_wait(motion, JOINT, target)  # stiff again, it obeys


def test_angle_interpolation_blocks_until_its_last_keyframe(motion: Any) -> None:
    q0 = angle(motion)
    a1 = free_target(motion, JOINT, 0.2)
    t0 = time.monotonic()
    motion.angleInterpolation(JOINT, [a1, q0], [0.3, 0.6], True)
    took = time.monotonic() - t0
    assert 0.55 <= took <= 1.5
    assert angle(motion) == pytest.approx(q0, abs=1e-6)


def test_get_limits_matches_the_profile_urdf(motion: Any, profile: RobotProfile, model: KinematicModel) -> None:
    hands = {g.joint: g.speed for g in profile.grippers.values()}
    for name in motion.getBodyNames("Body"):
        rows = motion.getLimits(name)
        assert len(rows) == 1 and len(rows[0]) == 4, name
        lo, hi, vel, effort = rows[0]
        j = model.joints[name]
        assert (lo, hi, effort) == pytest.approx((j.lower, j.upper, j.effort)), name
        assert vel == pytest.approx(hands.get(name, j.velocity)), name  # URDFs give hands no speed
        assert vel > 0, name
    assert len(motion.getLimits("RArm")) == len(motion.getBodyNames("RArm"))


def test_rest_clears_robot_is_wake_up_and_wake_up_restores_it(motion: Any, posture: Any) -> None:
    assert motion.robotIsWakeUp()
    try:
        motion.rest()
        assert not motion.robotIsWakeUp()
        assert motion.getStiffnesses("Body") == [0.0] * len(motion.getBodyNames("Body"))
        assert posture.getPosture() == "rest"
        q0 = angle(motion)
        motion.setAngles(JOINT, free_target(motion, JOINT, 0.3), 1.0)
        time.sleep(0.2)
        assert angle(motion) == pytest.approx(q0, abs=1e-9)  # limp: no motion
    finally:
        motion.wakeUp()
    assert motion.robotIsWakeUp()
    assert motion.getStiffnesses("Body") == [1.0] * len(motion.getBodyNames("Body"))
    move_and_wait(motion, JOINT, free_target(motion, JOINT, 0.2))


# ------------------------------------------------------------------- camera
@pytest.mark.parametrize("resolution", sorted(RESOLUTIONS))
def test_image_size_layers_and_bytes_for_every_resolution_and_colour_space(video: Any, resolution: int) -> None:
    w, h = RESOLUTIONS[resolution]
    rgb: bytes | None = None
    for cs, (layers, bpp) in COLOR_SPACES.items():
        cam = TOP_CAMERA if cs in (K_RGB, K_BGR) else DEPTH_CAMERA
        handle = video.subscribeCamera(f"test_{resolution}_{cs}", cam, resolution, cs, 15)
        try:
            assert video.getResolution(handle) == resolution and video.getColorSpace(handle) == cs
            img = video.getImageRemote(handle)
            video.releaseImage(handle)
        finally:
            video.unsubscribe(handle)
        assert len(img) == 12
        assert (img[0], img[1], img[2], img[3], img[7]) == (w, h, layers, cs, cam), cs
        assert isinstance(img[6], (bytes, bytearray, memoryview)), type(img[6])  # a raw buffer, not a str
        assert len(img[6]) == w * h * bpp, cs
        assert img[8] > 0 > img[10] and img[9] > 0 > img[11]  # left, top, right, bottom angles
        if cs == K_RGB:
            rgb = bytes(img[6])
        elif cs == K_BGR:  # the same pixels, channels reversed
            assert rgb is not None
            a = np.frombuffer(rgb, np.uint8).reshape(h, w, 3)
            b = np.frombuffer(bytes(img[6]), np.uint8).reshape(h, w, 3)
            assert np.array_equal(a[..., ::-1], b) and not np.array_equal(a, b)


def _image(video: Any, colorspace: int, cam: int = DEPTH_CAMERA, resolution: int = K_QVGA) -> Any:
    handle = video.subscribeCamera(f"test_depth_{colorspace}", cam, resolution, colorspace, 15)
    try:
        return video.getImageRemote(handle)
    finally:
        video.unsubscribe(handle)


def test_depth_is_in_millimetres(video: Any, profile: RobotProfile, model: KinematicModel) -> None:
    """The kinematic world's camera faces a flat wall: kDepth is its distance in mm, kDistance the length
    of each pixel's ray to it (longer toward the corners), kXYZ the points in x-forward y-left z-up."""
    wall = KinematicWorld(profile, model).wall
    spec = next(iter(profile.cameras.values()))
    w, h = RESOLUTIONS[K_QVGA]
    depth = np.frombuffer(bytes(_image(video, K_DEPTH)[6]), "<u2").reshape(h, w)
    assert np.all(depth == round(wall * 1000))
    dist = np.frombuffer(bytes(_image(video, K_DISTANCE)[6]), "<u2").reshape(h, w).astype(float)
    assert dist[h // 2, w // 2] == pytest.approx(wall * 1000, abs=2)
    tx, ty = math.tan(math.radians(spec.hfov_deg) / 2), math.tan(math.radians(spec.vfov_deg) / 2)
    corner = wall * 1000 * math.sqrt(1 + tx * tx + ty * ty)
    for c in (dist[0, 0], dist[0, -1], dist[-1, 0], dist[-1, -1]):
        assert c == pytest.approx(corner, rel=0.02)
    assert np.all(dist >= depth - 1)
    xyz = np.frombuffer(bytes(_image(video, K_XYZ)[6]), "<f4").reshape(h, w, 3)
    np.testing.assert_allclose(xyz[..., 0], wall, atol=1e-3)
    assert xyz[h // 2, 0, 1] == pytest.approx(wall * tx, rel=0.02)  # left edge: +y
    assert xyz[h // 2, -1, 1] == pytest.approx(-wall * tx, rel=0.02)
    assert xyz[0, w // 2, 2] == pytest.approx(wall * ty, rel=0.02)  # top edge: +z
    assert xyz[-1, w // 2, 2] == pytest.approx(-wall * ty, rel=0.02)


def test_six_subscriptions_per_name_get_distinct_handles(video: Any) -> None:
    handles = [video.subscribeCamera("six", TOP_CAMERA, K_QVGA, K_RGB, 15) for _ in range(6)]
    try:
        assert len(set(handles)) == 6 and handles[0] == "six"
        assert set(handles) <= set(video.getSubscribers())
    finally:
        for hd in handles:
            video.unsubscribe(hd)
    assert not set(handles) & set(video.getSubscribers())


# ---------------------------------------------------------------- bad input
def _unsubscribed_handle(video: Any) -> str:
    hd = video.subscribeCamera("gone", TOP_CAMERA, K_QVGA, K_RGB, 15)
    video.unsubscribe(hd)
    return hd


def _seventh_subscription(video: Any) -> None:
    handles = [video.subscribeCamera("seven", TOP_CAMERA, K_QVGA, K_RGB, 15) for _ in range(6)]
    try:
        video.subscribeCamera("seven", TOP_CAMERA, K_QVGA, K_RGB, 15)
    finally:
        for hd in handles:
            video.unsubscribe(hd)


BAD_CALLS: dict[str, Callable[[Any, Any, Any], Any]] = {
    "angle_is_a_string": lambda m, v, mem: m.setAngles(JOINT, "high", 0.5),
    "name_is_a_number": lambda m, v, mem: m.getAngles(42, True),
    "fraction_above_one": lambda m, v, mem: m.setAngles(JOINT, 0.1, 2.0),
    "angle_is_nan": lambda m, v, mem: m.setAngles(JOINT, math.nan, 0.5),
    "wrong_list_length": lambda m, v, mem: m.setAngles("RArm", [0.1, 0.2], 0.5),
    "missing_argument": lambda m, v, mem: m.setAngles(JOINT, 0.1),
    "unknown_joint": lambda m, v, mem: m.getAngles("RElbowPitch", True),
    "unknown_chain": lambda m, v, mem: m.setAngles("RLeg", [0.0] * 6, 0.5),
    "unknown_limits": lambda m, v, mem: m.getLimits("NoSuchJoint"),
    "unknown_camera": lambda m, v, mem: v.subscribeCamera("bad_cam", 9, K_QVGA, K_RGB, 15),
    "unknown_resolution": lambda m, v, mem: v.subscribeCamera("bad_res", TOP_CAMERA, 7, K_RGB, 15),
    "unknown_colour_space": lambda m, v, mem: v.subscribeCamera("bad_cs", TOP_CAMERA, K_QVGA, 99, 15),
    "image_after_unsubscribe": lambda m, v, mem: v.getImageRemote(_unsubscribed_handle(v)),
    "unsubscribe_twice": lambda m, v, mem: v.unsubscribe(_unsubscribed_handle(v)),
    "seventh_subscription": lambda m, v, mem: _seventh_subscription(v),
    "unknown_memory_key": lambda m, v, mem: mem.getData("Device/SubDeviceList/NoSuchJoint/Position/Sensor/Value"),
}


@pytest.mark.parametrize("case", list(BAD_CALLS))
def test_bad_input_is_a_runtime_error_and_the_stub_serves_on(motion: Any, video: Any, memory: Any,
                                                             case: str) -> None:
    q0 = motion.getAngles("Body", True)
    with pytest.raises(RuntimeError):
        BAD_CALLS[case](motion, video, memory)
    # the next calls are served, and nothing moved
    assert motion.getAngles("Body", True) == pytest.approx(q0, abs=1e-9)
    img = _image(video, K_RGB, TOP_CAMERA)
    assert (img[0], img[1]) == RESOLUTIONS[K_QVGA]
    move_and_wait(motion, JOINT, free_target(motion, JOINT, 0.05))


# ------------------------------------------------------------------- safety
STOP_WITHIN = 0.15  # s after a client's kill by which its motion must have stopped
CLIENT = textwrap.dedent("""
    import sys, qi
    s = qi.Session()
    s.connect(sys.argv[1])
    s.service("ALMotion").setAngles(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))
    print("sent", flush=True)
    sys.stdin.read()  # until killed
""")


def test_a_client_killed_mid_motion_leaves_the_joint_stopped(stub: StubProcess, motion: Any) -> None:
    """The stub watches its port: when a client's connection goes (here SIGKILL, no goodbye), the
    motion it started stops within a watch period or two, far short of its target."""
    lo, hi = motion.getLimits(JOINT)[0][:2]
    q0 = angle(motion)
    target = hi if hi - q0 > q0 - lo else lo
    fraction = 0.05
    speed = fraction * motion.getLimits(JOINT)[0][2]
    assert abs(target - q0) / speed > 3.0  # the motion would last seconds: the test sees it cut short
    child = subprocess.Popen([sys.executable, "-c", CLIENT, stub.url, JOINT, repr(target), repr(fraction)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None
        lines = [child.stdout.readline().strip() for _ in range(1)]
        while lines[-1] != "sent" and lines[-1] and len(lines) < 20:  # libqi may log a line or two first
            lines.append(child.stdout.readline().strip())
        assert lines[-1] == "sent", lines
        assert wait_for(lambda: abs(angle(motion) - q0) > 0.01, 2.0), "the client's motion never started"
        child.kill()
        t_kill = time.monotonic()
        q_kill = angle(motion)
    finally:
        if child.poll() is None:
            child.kill()
        child.wait(timeout=10)
    samples: list[tuple[float, float]] = []
    for _ in range(200):  # 0.5 s of readings from this test's own session
        now = time.monotonic()
        if now - t_kill > 0.5:
            break
        samples.append((now - t_kill, angle(motion)))
        time.sleep(0.0025)
    assert samples[-1][0] > 0.45
    moved_at = [t for (t, q), (_, q_prev) in zip(samples[1:], samples, strict=False) if abs(q - q_prev) > 1e-9]
    stopped_after = max(moved_at, default=0.0)
    # ~100 ms, with room for loopback and scheduling noise (measured: 25-55 ms on an idle machine)
    assert stopped_after < STOP_WITHIN, f"still moving {stopped_after * 1000:.0f} ms after the kill"
    final = samples[-1][1]
    assert abs(final - q_kill) <= speed * STOP_WITHIN
    assert abs(target - final) > 0.5 * abs(target - q0)  # stopped well short of the target
    assert all(abs(q - final) < 1e-9 for t, q in samples if t > 0.25)  # and stays stopped
    # the module's own session still commands the robot: the stop was the lost client's motion
    move_and_wait(motion, JOINT, q0)
