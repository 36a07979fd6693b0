"""The PyBullet backend's render paths: the EGL plugin and the ray caster against TinyRenderer, on the same scene."""

from __future__ import annotations

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.errors import BackendUnavailableError, CommandError
from romeo_sdk.evaluation.handle_error import ground_truth_error
from romeo_sdk.world.door_spec import DoorSpec
from tests.conftest import mesh_handle_dirs
from tests.test_perception_sim import _head_camera_view, _track


def _look_frame(renderer: str, spec: DoorSpec, resolution: str):
    """One noiseless frame from the door app's look posture."""
    from apps.door_opening.config import DoorAppConfig

    look = DoorAppConfig.for_robot("romeo").postures
    try:
        robot = open_robot(f"pybullet?renderer={renderer}&noise=0", world=spec, seed=0)
    except BackendUnavailableError as e:  # pragma: no cover - a machine without an EGL driver
        pytest.skip(str(e))
    with robot as r:
        arm = r.profile.arm_on(spec.robot.shoulder)
        r.head.set_targets({j: look[arm.name]["look_door"][j] for j in r.head.joint_names}, speed=0.5)
        r.clock.sleep(1.5)
        r.camera.set_resolution(resolution)
        return r.camera.read()


# each path's mean colour against TinyRenderer's: the EGL plugin lights by its own, brighter
# light; the ray caster by the ambient and diffuse terms TinyRenderer is given
COLOUR_BOUND = {"egl": 40.0, "raycast": 3.0}
# the 99th percentile sits on edges: the ray caster draws a cylinder at its radius, PyBullet's
# renderers about half a millimetre fatter (raycast.py), a pixel more of lever outline
P99_BOUND = {"egl": 1e-3, "raycast": 2e-3}


@pytest.mark.xdist_group("egl")
@pytest.mark.parametrize(("renderer", "resolution"), [("egl", "qvga"), ("egl", "vga"), ("raycast", "qvga")])
def test_each_path_sees_the_depth_tinyrenderer_sees_and_repeats_itself(renderer, resolution):
    spec = DoorSpec.random(1)
    tiny = _look_frame("tiny", spec, resolution)
    other = _look_frame(renderer, spec, resolution)
    again = _look_frame(renderer, spec, resolution)
    assert np.array_equal(other.rgb, again.rgb) and np.array_equal(other.depth, again.depth, equal_nan=True)
    assert other.rgb.shape == tiny.rgb.shape and other.depth.shape == tiny.depth.shape
    both = np.isfinite(tiny.depth) & np.isfinite(other.depth)
    assert both.mean() > 0.5  # the door fills the view
    assert (np.isfinite(tiny.depth) != np.isfinite(other.depth)).mean() < 0.002
    dz = np.abs(other.depth - tiny.depth)[both]
    # half a pixel of misalignment would put the median at millimetres on this slanted door
    assert np.median(dz) < 1e-4 and np.percentile(dz, 99) < P99_BOUND[renderer], (np.median(dz),
                                                                                  np.percentile(dz, 99))
    drgb = other.rgb.astype(float).mean((0, 1)) - tiny.rgb.astype(float).mean((0, 1))
    assert np.all(np.abs(drgb) < COLOUR_BOUND[renderer]), drgb


@pytest.mark.xdist_group("egl")
@pytest.mark.parametrize("renderer", ["egl", "raycast"])
def test_the_localizer_finds_procedural_and_mesh_handles_on_each_path(renderer):
    specs = [DoorSpec.random(1)]
    for d in mesh_handle_dirs()[:1]:
        mesh = DoorSpec.random(2)
        mesh.handle.kind, mesh.handle.mesh_dir = "mesh", str(d)
        specs.append(mesh)
    for spec in specs:
        try:
            seq, T_true = _head_camera_view(spec, 1, frames=3, backend=f"pybullet?renderer={renderer}")
        except BackendUnavailableError as e:  # pragma: no cover
            pytest.skip(str(e))
        _, last = _track(seq)
        assert last.ok, last.summary()
        err = ground_truth_error(last, T_true)
        # the tolerances of the TinyRenderer tests of the same views (test_perception_sim)
        assert err["position_mm"] < 10.0 and err["axis_deg"] < 4.0 and err["normal_deg"] < 1.0, err


def _hand_frame(backend: str):
    """A noiseless VGA frame with the right hand and its wrist fiducial in view."""
    from romeo_sdk.bench import _aim_and_ready

    spec = DoorSpec.random(1)
    with open_robot(backend, world=spec, seed=0) as r:
        assert _aim_and_ready(r, spec)
        r.camera.set_resolution("vga")
        return r.camera.read()


@pytest.mark.xdist_group("egl")
def test_the_ray_caster_draws_the_wrist_fiducial_and_samples_where_it_is_told(monkeypatch):
    """The fiducial's black cells where TinyRenderer draws them; and with its rays through the intrinsics'
    pixel centres, the ray caster agrees with the EGL plugin at OpenGL's own pixel centres, which is how
    TinyRenderer was found to sample half a pixel off them (camera.PIXEL_OFFSET)."""
    import cv2
    import romeo_backend_pybullet.backend as pb_backend
    import romeo_backend_pybullet.raycast as raycast

    tiny = _hand_frame("pybullet?noise=0")
    ray = _hand_frame("pybullet?renderer=raycast&noise=0")
    black = [(f.rgb.max(2) < 40).astype(np.uint8) for f in (tiny, ray)]
    assert black[0].sum() > 100  # the fiducial's cells are in view
    near = [cv2.dilate(b, np.ones((3, 3), np.uint8)).astype(bool) for b in black]
    # TinyRenderer maps textures affinely in the image, the ray caster exactly: a pixel apart at most
    assert (black[1].astype(bool) & near[0]).sum() > 0.95 * black[1].sum()
    assert (black[0].astype(bool) & near[1]).sum() > 0.95 * black[0].sum()

    class Centred(raycast.RaycastRenderer):
        def __init__(self, p, textures=None):
            super().__init__(p, textures, pixel_shift=(0.0, 0.0))

    monkeypatch.setattr(pb_backend, "RaycastRenderer", Centred)
    monkeypatch.setitem(pb_backend.PIXEL_OFFSET, "egl", (0.5, 0.5))
    centred = _hand_frame("pybullet?renderer=raycast&noise=0")
    try:
        egl = _hand_frame("pybullet?renderer=egl&noise=0")
    except BackendUnavailableError as e:  # pragma: no cover
        pytest.skip(str(e))
    # the door and the wall, away from the edges where the two disagree in shape (see raycast.py)
    ok = [np.isfinite(f.depth) for f in (centred, egl, tiny)]
    same = ok[0] & ok[1] & ok[2] & (np.abs(centred.depth - tiny.depth) < 0.005)
    off_egl = np.median(np.abs(centred.depth - egl.depth)[same])
    off_tiny = np.median(np.abs(centred.depth - tiny.depth)[same])
    assert off_egl < 1e-4 and off_tiny > 5 * off_egl, (off_egl, off_tiny)


def test_an_unknown_renderer_is_refused_with_the_choices():
    with pytest.raises(CommandError, match="renderer 'opengl' unknown; choose one of tiny, egl, raycast"):
        open_robot("pybullet?renderer=opengl")


def _noise_as_first_written(depth, k, noise, rng):
    """The depth noise model in its first, plain form: the fast one must give its frames to the bit."""
    d = depth.astype(np.float32, copy=True)
    with np.errstate(invalid="ignore"):
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
    z = np.nan_to_num(d, nan=0.0)
    sigma = noise["k"] * z * z
    d = d + (rng.standard_normal(d.shape).astype(np.float32) * sigma.astype(np.float32))
    pad = np.pad(np.nan_to_num(depth, nan=10.0), 1, mode="edge")
    c = pad[1:-1, 1:-1]
    diff = np.maximum.reduce([np.abs(c - pad[:-2, 1:-1]), np.abs(c - pad[2:, 1:-1]),
                              np.abs(c - pad[1:-1, :-2]), np.abs(c - pad[1:-1, 2:])])
    d[(diff > noise["edge_jump"]) & (rng.random(d.shape) < noise["edge_dropout"])] = np.nan
    d = (np.round(d / noise["quantum"]) * noise["quantum"]).astype(np.float32)
    with np.errstate(invalid="ignore"):
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
    return d


def test_the_depth_noise_model_keeps_its_frames_and_its_statistics():
    from romeo_backend_pybullet.camera import apply_noise

    from romeo_sdk.parts.camera import intrinsics_for
    from romeo_sdk.profiles import load_profile

    spec = next(iter(load_profile("romeo").cameras.values()))
    k = intrinsics_for(spec, "qvga")
    depth = np.full((k.height, k.width), 1.5, np.float32)
    depth[:, : k.width // 2] = 1.0  # one depth edge down the middle
    depth[-20:, -20:] = np.nan  # a hole: what hits nothing
    depth[0, :10] = 0.01  # nearer than the sensor sees
    fast = apply_noise(depth, k, spec.noise, np.random.default_rng(3))
    assert np.array_equal(fast, _noise_as_first_written(depth, k, spec.noise, np.random.default_rng(3)),
                          equal_nan=True)
    assert np.all(np.isnan(fast[0, :10]))
    flat = fast[5:-25, k.width // 2 + 5:-25]
    flat = flat[np.isfinite(flat)]
    assert np.std(flat) == pytest.approx(spec.noise["k"] * 1.5**2, rel=0.25)  # sigma = k z^2
    assert np.allclose(flat / spec.noise["quantum"], np.round(flat / spec.noise["quantum"]), atol=1e-3)
    assert np.isnan(fast[-20:, -20:]).all()
    edge = np.isnan(fast[2:-2, k.width // 2 - 1: k.width // 2 + 1]).mean()
    assert edge == pytest.approx(spec.noise["edge_dropout"], abs=0.1)  # dropouts sit at the edge...
    assert np.isnan(fast[2:-2, 5: k.width // 2 - 5]).mean() == 0.0  # ...not over the surface


@pytest.mark.xdist_group("egl")
def test_the_perception_evaluation_renders_on_the_path_it_is_given(tmp_path):
    """``romeo eval perception --backend pybullet?renderer=raycast`` judges the views of that path (its
    JSON says which); a backend without the simulator's ground truth is refused before any view."""
    import json

    from romeo_sdk.cli.main import main

    common = ["eval", "perception", "--views", "2", "--seed", "5", "--noise", "none"]
    for name in ("tiny", "raycast"):
        assert main([*common, "--backend", f"pybullet?renderer={name}", "--json", str(tmp_path / f"{name}.json")]) == 0
    tiny, ray = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("tiny", "raycast"))
    assert ray["backend"] == "pybullet?renderer=raycast"
    for a, b in zip(tiny["per_view"], ray["per_view"], strict=True):
        assert a["door"] == b["door"] and a["methods"]["ours"]["status"] == b["methods"]["ours"]["status"]
        if a["methods"]["ours"]["status"] == "ok":  # the same scene seen the same way, by another renderer
            assert abs(a["methods"]["ours"]["position_mm"] - b["methods"]["ours"]["position_mm"]) < 3.0
    assert main([*common, "--backend", "replay:run.mcap", "--json", str(tmp_path / "x.json")]) != 0
    assert not (tmp_path / "x.json").exists()
