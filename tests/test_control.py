"""The whole-body QP, its loops and the limits they keep, on the model and on PyBullet."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from romeo_sdk import open_robot
from romeo_sdk.cli.main import main
from romeo_sdk.control.motion import ArmLoop
from romeo_sdk.control.pbvs import AdaptiveGain, PBVSConfig, servo
from romeo_sdk.control.posture import drive_to
from romeo_sdk.control.qp_osqp import project_to_box
from romeo_sdk.control.safety import limit_velocity
from romeo_sdk.control.whole_body import ControlError, WholeBodyController
from romeo_sdk.geometry import make_T, pose_error, so3_exp
from romeo_sdk.model import KinematicModel
from romeo_sdk.parts.arm import margined_limits
from romeo_sdk.profiles.profile import load_profile
from romeo_sdk.world.door_spec import DoorSpec, RobotPlacement

PROFILE = load_profile("romeo")
MODEL = KinematicModel(PROFILE)


@pytest.fixture(scope="module")
def wbc():
    return WholeBodyController(PROFILE, MODEL)


def _ready(w) -> np.ndarray:
    ready = PROFILE.postures["ready"]
    return np.array([ready.get(j, 0.0) for j in w.joint_names])


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(q=st.lists(unit, min_size=8, max_size=8), dp=st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3),
       dw=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3))
def test_qp_output_never_leaves_the_limits(wbc, q, dp, dw):
    """Any measured state inside the limits, any target: the step stays inside position and speed limits."""
    lo, hi = wbc.lower[:8], wbc.upper[:8]
    q = lo + (np.asarray(q) + 1) / 2 * (hi - lo)
    wbc.set_state(q)
    T = wbc.T_base_tip()
    goal = make_T(so3_exp(dw) @ T[:3, :3], T[:3, 3] + np.asarray(dp))
    res = wbc.step_pose(goal)
    if not res.ok:  # infeasible is allowed (and reported), motion is not
        assert np.all(res.velocities == 0) and res.reason
        return
    assert np.all(np.abs(res.velocities) <= wbc.vmax[:8] + 1e-9)
    q1 = q + res.velocities * wbc.dt
    assert np.all(q1 >= lo - 1e-9) and np.all(q1 <= hi + 1e-9)


@settings(max_examples=80, deadline=None)
@given(v=st.lists(st.floats(-50, 50, allow_nan=False), min_size=8, max_size=8),
       q=st.lists(unit, min_size=8, max_size=8))
def test_safety_layer_output_never_leaves_the_limits(v, q):
    names = (*PROFILE.arms["right_arm"].joints, *PROFILE.arms["right_arm"].whole_body_joints)
    lim = margined_limits(MODEL, names, PROFILE.control)
    qv = lim.lower + (np.asarray(q) + 1) / 2 * (lim.upper - lim.lower)
    out = limit_velocity(np.asarray(v), qv, lim, PROFILE.control.tick)
    assert np.all(np.abs(out) <= lim.velocity + 1e-12)
    q1 = qv + out * PROFILE.control.tick
    assert np.all(q1 >= lim.lower - 1e-9) and np.all(q1 <= lim.upper + 1e-9)


def test_bad_targets_are_rejected(wbc):
    wbc.set_state(_ready(wbc))
    for bad in (np.full(6, np.nan), np.array([0, 0, np.inf, 0, 0, 0]), np.zeros(5)):
        with pytest.raises(ControlError):
            wbc.step_twist(bad)
    T = wbc.T_base_tip()
    T[0, 3] = np.nan
    with pytest.raises(ControlError):
        wbc.step_pose(T)
    with pytest.raises(ControlError):
        wbc.set_state(np.full(8, np.nan))


def test_no_velocity_spike_at_a_singularity(wbc):
    """Arm straight (elbow and wrist at 0): a twist along the arm cannot be made; no spike either."""
    q = np.zeros(8)
    q[0] = 0.0  # shoulder pitch 0: the arm points forward, fully stretched
    q[3] = 0.02
    wbc.set_state(q)
    prev = None
    for _ in range(30):
        wbc.set_state(q)
        res = wbc.step_twist(np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]))  # straight out along the arm
        assert res.ok
        assert np.all(np.abs(res.velocities) <= wbc.vmax[:8] + 1e-9)
        if prev is not None:
            assert np.max(np.abs(res.velocities - prev)) < 0.5  # rad/s between ticks
        prev = res.velocities
        q = q + res.velocities * wbc.dt


def test_pose_limited_by_the_joint_limits_says_which(wbc):
    q = _ready(wbc)
    wbc.set_state(q)
    T = wbc.T_base_tip()
    goal = make_T(so3_exp([0, 0, 2.5]) @ T[:3, :3], T[:3, 3])  # a wrist turn no joint range allows
    for _ in range(300):
        wbc.set_state(q)
        res = wbc.step_pose(goal)
        q = q + res.velocities * wbc.dt
    assert res.orientation_error > 0.3
    assert any("limit" in s for s in res.limiting), res.limiting


def test_scoped_settings_come_back_however_the_block_ends(wbc):
    q = _ready(wbc)
    goal = None

    def step() -> np.ndarray:
        """The step once the arm is up to speed: the braking plan lets each step differ from the
        velocities the arm holds by a tick's acceleration only."""
        nonlocal goal
        wbc.set_state(q)
        if goal is None:
            goal = wbc.T_base_tip()
            goal[0, 3] += 0.2  # far: the speed limit decides the step
        v = np.zeros(len(wbc.joint_names))
        for _ in range(40):
            wbc.set_state(q, held=v)
            v = wbc.step_pose(goal, limit_speed=True).velocities
        return v

    before = step()
    cfg0 = (wbc.config.max_linear_speed, wbc.config.return_speed, wbc.orientation_weight, wbc.posture_weight)
    with pytest.raises(RuntimeError, match="the pull failed"):
        with wbc.scoped(max_linear_speed=4 * cfg0[0], return_speed=0.0, orientation_weight=0.0):
            wbc.set_posture_weight(5.0)  # a plan inside the block
            assert np.linalg.norm(step()) > 1.5 * np.linalg.norm(before)
            raise RuntimeError("the pull failed")
    assert (wbc.config.max_linear_speed, wbc.config.return_speed, wbc.orientation_weight,
            wbc.posture_weight) == cfg0
    np.testing.assert_allclose(step(), before, atol=1e-9)
    with pytest.raises(ControlError, match="max_linear_speed"):
        with wbc.scoped(max_linear_speed=float("nan")):
            pass
    assert wbc.config.max_linear_speed == cfg0[0]


def test_each_step_stays_within_a_tick_of_acceleration_of_what_the_arm_holds(wbc):
    """The QP plans within the safety layer's braking plan, so the layer has nothing to cut."""
    q = _ready(wbc)
    wbc.set_state(q)
    goal = wbc.T_base_tip()
    goal[0, 3] += 0.2
    a = wbc.accel
    assert np.any(a > 0.0), "ROMEO's profile has a braking plan"
    v = np.zeros(len(wbc.joint_names))
    for _ in range(30):
        wbc.set_state(q, held=v)
        v1 = wbc.step_pose(goal, limit_speed=True).velocities
        assert np.all(np.abs(v1 - v) <= a * wbc.dt + 1e-9), (v1 - v) / wbc.dt
        v = v1
    assert np.max(np.abs(v)) > 2 * np.min(a * wbc.dt)  # it came up to speed, tick by tick
    with pytest.raises(ControlError, match="held velocities"):
        wbc.set_state(q, held=np.zeros(3))


def test_a_bounded_joint_stays_in_its_bound_and_clearing_restores_it(wbc):
    """The door app bounds the trunk so the other arm stays clear of a swinging panel."""
    lo0, hi0 = wbc.joint_range("TrunkYaw")
    i = wbc.joint_names.index("TrunkYaw")
    q = _ready(wbc)
    q[i] = 0.0
    wbc.set_state(q)
    T = wbc.T_base_tip()
    goal = make_T(so3_exp([0, 0, 1.2]) @ T[:3, :3], T[:3, 3] + np.array([0.0, 0.25, 0.0]))  # the trunk would help
    wbc.bound_joint("TrunkYaw", -0.05, 0.05)
    try:
        for _ in range(200):
            wbc.set_state(q)
            res = wbc.step_pose(goal)
            q = q + res.velocities * wbc.dt
            assert -0.05 - 1e-9 <= q[i] <= 0.05 + 1e-9
    finally:
        wbc.clear_bounds()
    assert wbc.joint_range("TrunkYaw") == (lo0, hi0) and wbc.lower[i] == lo0 and wbc.upper[i] == hi0
    with pytest.raises(ControlError, match="not a joint"):
        wbc.bound_joint("LeftEar", 0, 1)
    with pytest.raises(ControlError, match="finite"):
        wbc.bound_joint("TrunkYaw", math.nan, 0.1)


def test_a_joint_pushed_past_its_bound_goes_no_further_and_the_others_do_not_lurch(wbc):
    """A held door pushes a wrist past its margined limit: the QP must not swing the arm to undo it.

    Solving from the clamped state (the old way) put the model's hand where the real one was
    not; on this state the QP then drove four joints at their speed limits for a 1.5 mm step.
    """
    q = np.array([0.509, -0.453, 0.203, 0.861, 0.261, -0.493, -0.764, -0.095])  # RWristYaw past -0.416
    i = wbc.joint_names.index("RWristYaw")
    assert q[i] < wbc.lower[i]
    wbc.set_state(q)
    wbc.reset_posture()
    T = wbc.T_base_tip()
    goal = make_T(so3_exp([0, 0, 0.08]) @ T[:3, :3], T[:3, 3] + np.array([-0.02, 0.01, 0.005]))
    for _ in range(20):
        wbc.set_state(q)
        res = wbc.step_pose(goal)
        assert res.ok
        assert np.max(np.abs(res.velocities)) < 1.0, res.velocities  # rad/s; the old answer was 3.6
        # it comes back, gently: at return_speed, or to its bound
        back = wbc.config.return_speed * wbc.dt
        assert q[i] + res.velocities[i] * wbc.dt >= min(q[i] + back, wbc.lower[i]) - 1e-9
        q = q + res.velocities * wbc.dt
    assert np.allclose(wbc.robot.get_joint_limits("RWristYaw"), [wbc.lower[i], wbc.upper[i]])  # bound restored


def test_hull_points_are_the_collision_hulls_in_the_link_frame(wbc):
    hull = wbc.hull_points("r_wrist")
    assert hull.shape[1] == 3 and len(hull) > 20
    assert np.max(np.linalg.norm(hull, axis=1)) < 0.2  # a hand-sized hull around its own link frame
    assert len(wbc.hull_points("RShoulderPitchLink")) == 0  # not one the QP checks


def test_self_collision_gap_is_clear_at_rest_and_negative_with_the_wrist_through_the_body(wbc):
    """Halfway along the straight joint line from where eval door 3's back-off left the right arm
    (forearm rolled over above the shoulder) to rest, the wrist passes through the body."""
    rest = {"RShoulderPitch": 1.45, "RShoulderYaw": -0.15, "RElbowRoll": 0.6, "RElbowYaw": 0.25,
            "RWristRoll": 1.57, "RWristYaw": 0.0, "RWristPitch": 0.0, "TrunkYaw": 0.0}
    start = {"RShoulderPitch": 2.16, "RShoulderYaw": 0.37, "RElbowRoll": 2.05, "RElbowYaw": 1.55,
             "RWristRoll": 0.0, "RWristYaw": 0.42, "RWristPitch": 0.41, "TrunkYaw": -0.72}
    mid = {j: (start[j] + rest[j]) / 2 for j in rest}
    assert wbc.self_collision_gap(rest) > 0.05
    assert wbc.self_collision_gap(start) > 0.01
    assert wbc.self_collision_gap(mid) < 0.0


def test_osqp_projection_keeps_the_hand_motion():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 8))
    v = rng.normal(size=8) * 2
    lo, hi = -np.ones(8), np.ones(8)
    clipped = project_to_box(v, lo, hi)
    kept = project_to_box(v, lo, hi, J)
    assert np.all(kept >= lo - 1e-6) and np.all(kept <= hi + 1e-6)
    assert np.linalg.norm(J @ (kept - v)) < np.linalg.norm(J @ (clipped - v))


def test_adaptive_gain_matches_its_definition():
    g = AdaptiveGain()
    assert g(0.0) == pytest.approx(1.5)
    assert g(1e3) == pytest.approx(0.12)
    h = 1e-6
    assert (g(h) - g(0.0)) / h == pytest.approx(-8.0, rel=1e-3)


# ------------------------------------------------------------------ on PyBullet
@pytest.fixture
def free_robot():
    """ROMEO with the door out of reach, the arm up in its ready posture."""
    spec = DoorSpec.random(5)
    spec.robot.forward = 1.2
    with open_robot("pybullet", world=spec, seed=1) as r:
        drive_to(r.right_arm, r.clock, r.profile.posture("ready", r.right_arm.joint_names), timeout=2.5)
        yield r


def test_move_to_reaches_and_an_unreachable_target_is_reported(free_robot):
    loop = ArmLoop(free_robot)
    T0 = loop.sync()
    goal = T0.copy()
    goal[:3, 3] += [0.06, -0.04, 0.05]
    rep = loop.move_to(goal, timeout=4.0)
    assert rep.outcome == "reached", rep
    assert pose_error(free_robot.ground_truth.T_base_hand(), goal)[0] < 0.003
    far = T0.copy()
    far[0, 3] += 0.8  # out of reach
    t0 = free_robot.clock.now()
    rep = loop.move_to(far, timeout=10.0)
    assert rep.outcome == "unreachable" and "short" in rep.reason, rep
    assert free_robot.clock.now() - t0 < 6.0  # gave up, did not chase until the timeout
    v = free_robot.right_arm.state().velocity
    free_robot.clock.sleep(0.05)
    assert np.max(np.abs(free_robot.right_arm.state().velocity)) < 0.05 and np.all(np.isfinite(v))


def test_a_guard_that_objects_stops_the_move_where_it_is(free_robot):
    loop = ArmLoop(free_robot)
    T0 = loop.sync()
    goal = T0.copy()
    goal[:3, 3] += [0.0, 0.0, 0.15]
    start = T0[2, 3]
    rep = loop.move_to(goal, timeout=4.0, guard=lambda: "too high" if loop.sync()[2, 3] > start + 0.04 else None)
    assert rep.outcome == "guarded" and rep.reason == "too high" and not rep.ok, rep
    free_robot.clock.sleep(0.1)
    # stopped a tick after the guard objected: nowhere near the goal 15 cm up
    assert start + 0.04 < loop.sync()[2, 3] < start + 0.07
    assert np.max(np.abs(free_robot.right_arm.state().velocity)) < 0.05


def test_a_straight_joint_move_stays_on_the_line_a_saturated_one_leaves(free_robot):
    arm, clock = free_robot.right_arm, free_robot.clock
    names = arm.joint_names
    q0 = arm.positions().copy()
    # from ready: the wrist rolls 1.9 rad (speed limit 1 rad/s), the shoulder and elbow move 0.6 rad (2-3 rad/s)
    moves = {"RWristRoll": -1.9, "RShoulderPitch": 0.6, "RElbowRoll": -0.4}
    goal = np.array([q0[i] + moves.get(n, 0.0) for i, n in enumerate(names)])

    def worst_deviation(straight: bool) -> float:
        drive_to(arm, clock, dict(zip(names, q0, strict=True)), timeout=6.0, straight=True)
        start = arm.positions().copy()
        d = goal - start
        off = []

        def sample(_t: float) -> None:
            q = arm.positions() - start
            s = float(q @ d / (d @ d))  # progress along the line
            off.append(float(np.max(np.abs(q - s * d))))

        assert drive_to(arm, clock, dict(zip(names, goal, strict=True)), timeout=6.0, on_tick=sample,
                        straight=straight)
        return max(off)

    # the per-joint loop saturates the wrist alone, and the shoulder and elbow arrive long before it
    assert worst_deviation(straight=False) > 0.1
    assert worst_deviation(straight=True) < 0.02


@pytest.mark.parametrize("frame", ["hand", "wrist", "base"])
def test_cartesian_moves_land_within_tolerance(free_robot, frame):
    loop = ArmLoop(free_robot)
    twist = np.array([0.04, 0.0, 0.03, 0.0, 0.0, 0.15])  # m/s, rad/s
    rep = loop.cartesian(twist, 1.0, frame=frame)
    assert rep.outcome == "done", rep
    assert rep.position_error < 0.005 and rep.orientation_error < math.radians(2)


def test_cartesian_move_in_a_fixed_frame_needs_the_frame(free_robot):
    loop = ArmLoop(free_robot)
    with pytest.raises(ControlError, match="T_base_frame"):
        loop.cartesian(np.zeros(6), 1.0, frame="door")
    T_base_door = make_T(so3_exp([0, 0, math.pi]), [0.5, 0, -0.9])
    rep = loop.cartesian(np.array([-0.05, 0, 0, 0, 0, 0]), 1.0, frame="door", T_base_frame=T_base_door)
    assert rep.outcome == "done", rep  # 5 cm toward the robot = +x in the base frame


def test_pbvs_converges_on_the_true_hand_pose(free_robot):
    loop = ArmLoop(free_robot, hand_pose=free_robot.ground_truth.T_base_hand)
    T0 = loop.T_base_hand()
    goal = make_T(so3_exp([0.05, -0.04, 0.06]) @ T0[:3, :3], T0[:3, 3] + [0.02, 0.015, -0.02])
    rep = servo(loop, goal, PBVSConfig(tol_position=0.001, tol_rotation=math.radians(1)))
    assert rep.outcome == "reached", rep
    pe, oe = pose_error(free_robot.ground_truth.T_base_hand(), goal)
    assert pe <= 0.0011 and oe <= math.radians(1.1)


def test_joint_offsets_make_forward_kinematics_miss_the_hand():
    spec = DoorSpec.random(5)
    spec.robot.forward = 1.2
    misses = {}
    for uri in ("pybullet", "pybullet?joint_offsets=1"):
        with open_robot(uri, world=spec, seed=3) as r:
            loop = ArmLoop(r)
            drive_to(r.right_arm, r.clock, r.profile.posture("ready", r.right_arm.joint_names), timeout=2.5)
            misses[uri] = pose_error(loop.sync(), r.ground_truth.T_base_hand())[0]
    assert misses["pybullet"] < 1e-5
    assert 0.003 < misses["pybullet?joint_offsets=1"] < 0.06


def test_bench_control_cli_writes_figures(tmp_path):
    out = tmp_path / "bc.json"
    assert main(["bench", "control", "--solves", "60", "--ticks", "30", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    for k in ("qp_solve_ms_median", "qp_solve_ms_p99", "tick_ms_median", "osqp_over_placo_ratio"):
        assert doc[k] > 0


def test_wrist_marker_gives_the_hand_pose():
    """The marker plate renders on the hand, is detected, and its depth-refined pose matches the truth."""
    from romeo_sdk.control.aim import head_toward
    from romeo_sdk.geometry import inv_T
    from romeo_sdk.perception.marker import MarkerDetector, T_frame_marker

    spec = DoorSpec.random(1)
    spec.robot = RobotPlacement(forward=0.38, lateral=0.0, yaw=0.0)  # straight ahead: hand and door in view
    with open_robot("pybullet", world=spec, seed=0) as r:
        drive_to(r.right_arm, r.clock, r.profile.posture("ready", r.right_arm.joint_names), timeout=2.5)
        r.head.set_targets(head_toward(r, r.ground_truth.T_base_hand("right_arm")[:3, 3]), speed=0.5)
        r.clock.sleep(1.0)
        r.clock.sleep(0.3)
        frame = r.camera.read()
        ms = r.profile.markers["wrist"]
        det = MarkerDetector(ms).detect(frame)
        assert det is not None
        loop = ArmLoop(r)
        T_wrist = loop.wbc.T_base(ms.frame)
        T_true = inv_T(frame.T_base_camera) @ T_wrist @ T_frame_marker(ms)  # no joint offsets: FK is true
        pe, oe = pose_error(det.T_camera_marker, T_true)
        assert pe < 0.002 and oe < math.radians(2.0), (pe, math.degrees(oe))


def test_visual_servo_converges_despite_joint_offsets():
    from romeo_sdk.evaluation.servo_eval import run_start

    fk = run_start(2, 0, "fk_with_offsets")
    vis = run_start(2, 0, "visual")
    assert vis["converged"], vis
    assert vis["true_position_error_m"] < 0.005
    assert fk["true_position_error_m"] > 2 * vis["true_position_error_m"]  # why the marker matters


def test_gaze_task_turns_the_head_toward_a_target():
    from romeo_sdk.control.whole_body import ControllerConfig

    w = WholeBodyController(PROFILE, MODEL, config=ControllerConfig(gaze=True))
    q = _ready(w)
    head = {"NeckYaw": 0.0, "NeckPitch": 0.0}
    cam = PROFILE.whole_body.gaze_frame
    target = np.array([0.4, -0.3, -0.1])  # ahead, to the right, low: where a handle would be
    angles = []
    for _ in range(200):
        w.set_state(q, head)
        T = w.T_base(cam)
        d = target - T[:3, 3]
        angles.append(math.degrees(math.acos(np.clip(T[:3, 2] @ d / np.linalg.norm(d), -1, 1))))
        res = w.step_pose(w.T_base_tip(), gaze_target=target)
        assert res.ok and res.head_targets
        head = res.head_targets
    assert angles[-1] < 0.5 * angles[0]


def test_what_blocked_a_step_is_found_when_asked_and_asking_changes_nothing():
    """The geometric diagnosis is computed lazily, from the step's own end state, and puts the model back."""
    a, b = WholeBodyController(PROFILE, MODEL), WholeBodyController(PROFILE, MODEL)
    q = _ready(a)
    a.set_state(q)
    T = a.T_base_tip()
    # into the chest: the self-collision rows must stop it
    goal = make_T(T[:3, :3], np.array([0.1, 0.0, T[2, 3]]))
    qa, qb, seen = q.copy(), q.copy(), set()
    for _ in range(250):
        a.set_state(qa)
        b.set_state(qb)
        ra, rb = a.step_pose(goal), b.step_pose(goal)
        seen.update(ra.limiting)  # asked every tick on a, never on b
        assert np.array_equal(a.T_base_tip(), b.T_base_tip())  # the model is back where it was
        assert np.array_equal(ra.velocities, rb.velocities)
        qa, qb = qa + ra.velocities * a.dt, qb + rb.velocities * b.dt
    assert ra.position_error > 0.05
    assert any(s.startswith("self-collision") for s in seen), seen
    assert any(s.startswith("self-collision") for s in rb.limiting), rb.limiting


def test_ik_reaches_a_reachable_pose_and_gives_up_early_on_an_unreachable_one(monkeypatch):
    from romeo_sdk.control.ik import KinematicIK

    arm = PROFILE.arms["right_arm"]
    joints = list(arm.joints) + list(arm.whole_body_joints)
    solver = KinematicIK(MODEL)
    ready = PROFILE.postures["ready"]
    # a pose the arm itself reached from another configuration is reachable
    solver.set({j: ready.get(j, 0.0) + 0.3 for j in joints})
    T_goal = solver.T_base(arm.tip_frame)
    solver.set(ready)
    assert solver.reach(arm.tip_frame, joints, T_goal, rot_weight=1.0, iterations=300) < 1e-3
    assert pose_error(solver.T_base(arm.tip_frame), T_goal)[1] < 2e-3
    # 2 m away is not: the solve stalls against the limits and stops well before its budget
    far = T_goal.copy()
    far[:3, 3] += [2.0, 0.0, 0.0]
    calls = {"n": 0}
    fk = solver.T_base

    def counted(frame):
        calls["n"] += 1
        return fk(frame)

    monkeypatch.setattr(solver, "T_base", counted)
    err = solver.reach(arm.tip_frame, joints, far, rot_weight=1.0, iterations=300)
    assert err > 1.0
    assert calls["n"] < 150, calls  # without the stall exit: all 300 iterations
