"""HandleLocalizer on PyBullet renders, judged against the simulator's ground truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.cli.main import main
from romeo_sdk.evaluation.handle_error import ground_truth_error
from romeo_sdk.evaluation.perception_eval import render_view, sample_view
from romeo_sdk.geometry import inv_T
from romeo_sdk.perception import HandleLocalizer, Status
from romeo_sdk.world.door_spec import DoorSpec
from tests.conftest import mesh_handle_dirs


def _head_camera_view(spec: DoorSpec, seed: int = 0, frames: int = 4, backend: str = "pybullet"):
    """What the robot sees in the door app's look posture for the arm on the side it stands for, plus the
    true handle in the camera frame."""
    from apps.door_opening.config import DoorAppConfig

    look = DoorAppConfig.for_robot("romeo").postures
    with open_robot(backend, world=spec, seed=seed) as r:
        arm = r.profile.arm_on(spec.robot.shoulder)
        r.head.set_targets({j: look[arm.name]["look_door"][j] for j in r.head.joint_names}, speed=0.5)
        r.clock.sleep(1.5)
        gt = r.ground_truth
        T_base_cam = r.camera.T_base_camera()
        seq = gt.render_camera(T_base_cam, "vga", frames)
        return seq, inv_T(T_base_cam) @ gt.T_base_handle()


def _track(seq):
    loc = HandleLocalizer()
    ests = [loc.localize(f) for f in seq]
    return ests[0], ests[-1]


@pytest.mark.parametrize("door_seed", [1, 6])
def test_procedural_lever_from_the_head_camera(door_seed):
    spec = DoorSpec.random(door_seed)
    seq, T_true = _head_camera_view(spec, door_seed)
    first, last = _track(seq)
    for est in (first, last):
        assert est.ok, est.summary()
        err = ground_truth_error(est, T_true)
        assert err["position_mm"] < 8.0 and err["axis_deg"] < 3.0 and err["normal_deg"] < 1.0, err
    assert last.length == pytest.approx(spec.handle.lever_length, abs=0.01)
    assert last.standoff == pytest.approx(spec.handle.standoff, abs=0.01)
    assert last.hinge_side == spec.hinge_side  # the robot's left is the camera's left here


def test_both_shared_mesh_handles():
    dirs = mesh_handle_dirs()
    if not dirs:
        pytest.skip("../shared/handles is not beside this clone (set ROMEO_HANDLES)")
    assert len(dirs) >= 2
    for d in dirs:
        spec = DoorSpec.random(2)
        spec.handle.kind, spec.handle.mesh_dir = "mesh", str(d)
        seq, T_true = _head_camera_view(spec)
        _, est = _track(seq)
        assert est.ok, f"{d.name}: {est.summary()}"
        err = ground_truth_error(est, T_true)
        assert err["position_mm"] < 10.0 and err["axis_deg"] < 4.0, (d.name, err)
        assert est.length == pytest.approx(0.08, abs=0.015)  # README: ~80 mm from the shaft axis


@pytest.mark.parametrize("kind", ["lever", "mesh"])
def test_a_short_lever_is_a_lever(kind):
    """A lever 4-5 cm long (shorter than any handle the app was developed on) is found, not refused by a
    shape bound: a procedural one, and a DoorGym mesh scaled down to a 4.8 cm reach."""
    spec = DoorSpec.random(1)
    if kind == "lever":
        spec.handle.lever_length, expect = 0.045, 0.045
    else:
        dirs = mesh_handle_dirs()
        if not dirs:
            pytest.skip("../shared/handles is not beside this clone (set ROMEO_HANDLES)")
        spec.handle.kind, spec.handle.mesh_dir = "mesh", str(dirs[0])
        spec.handle.mesh_scale, expect = 0.0006, 0.08 * 0.6  # mm to m, then to 60%: a 4.8 cm reach
    seq, T_true = _head_camera_view(spec.validate(), 1)
    _, est = _track(seq)
    assert est.ok, est.summary()
    err = ground_truth_error(est, T_true)
    assert err["position_mm"] < 10.0 and err["axis_deg"] < 5.0, err
    assert est.length == pytest.approx(expect, abs=0.012)


def test_bare_door_is_no_handle():
    spec = DoorSpec.random(4)
    spec.handle.kind = "none"
    seq, _ = _head_camera_view(spec, frames=2)
    for est in _track(seq):
        assert est.status is Status.NO_HANDLE, est.summary()


def test_hand_on_the_handle_does_not_drag_the_estimate():
    """The robot's own hand posed on the grip (by IK), seen from its head camera, while tracking."""
    errs = []
    for i in range(3):
        view = sample_view(11, i, [], only="hand")
        view.hand_mode = "on"
        seq, _, T_true, info = render_view(view, noise=True, frames=4)
        assert info["hand_distance"] < 0.06, info  # the scene really has the hand at the grip
        loc = HandleLocalizer()
        ests = [loc.localize(f) for f in seq]
        assert all(e.ok for e in ests), [e.summary() for e in ests]
        errs.append(ground_truth_error(ests[-1], T_true)["position_mm"])
    assert max(errs) < 10.0, errs


def test_eval_cli_writes_figures_and_a_report(tmp_path, capsys):
    out = tmp_path / "perc.json"
    assert main(["eval", "perception", "--views", "4", "--seed", "3", "--method", "both", "--frames", "3",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    for key in ("detection_rate", "false_positive_rate", "position_error_mm_median", "position_error_mm_p95",
                "axis_error_deg_median", "normal_error_deg_median", "hand_occlusion_error_mm_median",
                "hz_median"):
        assert key in doc and key in doc["methods"]["seed"]
    assert 0.0 <= doc["detection_rate"] <= 1.0
    assert len(doc["per_view"]) == 4
    assert out.with_suffix(".png").stat().st_size > 20_000
    printed = capsys.readouterr().out
    assert "detection_rate" in printed and "seed" in printed


def test_eval_views_are_reproducible():
    a = sample_view(7, 3, mesh_handle_dirs())
    b = sample_view(7, 3, mesh_handle_dirs())
    assert a.spec.to_dict() == b.spec.to_dict() and a.distance == b.distance
    s1, _, T1, _ = render_view(a, noise=True, frames=2)
    s2, _, T2, _ = render_view(b, noise=True, frames=2)
    assert np.array_equal(s1[-1].depth, s2[-1].depth, equal_nan=True) and np.array_equal(T1, T2)
