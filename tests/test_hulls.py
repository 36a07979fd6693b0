"""The QP's cached convex collision meshes: the same polytopes as the URDF's meshes, made once."""

from __future__ import annotations

import os

import numpy as np
import pytest

from romeo_sdk.control import hulls
from romeo_sdk.control.whole_body import WholeBodyController
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import load_profile

PROFILE = load_profile("romeo")
MODEL = KinematicModel(PROFILE)
WRIST = "example-robot-data/robots/romeo_description/meshes/V1/collision/RWristPitch.dae"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(hulls.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def _directions(n: int = 300) -> np.ndarray:
    d = np.random.default_rng(0).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_a_hull_has_the_meshs_extent_in_every_direction_with_fewer_points(cache):
    import coal

    mesh = MODEL.package_dir / WRIST
    out = hulls.hull_mesh(mesh)
    assert out is not None and out.parent.parent == cache
    full = np.asarray(coal.MeshLoader().load(str(mesh), np.ones(3)).vertices())
    hull = np.asarray(coal.MeshLoader().load(str(out), np.ones(3)).vertices())
    d = _directions()
    # the support function is what GJK sees of a convex shape: it must not change
    assert np.max(np.abs((full @ d.T).max(0) - (hull @ d.T).max(0))) < 1e-9
    assert len(np.unique(hull, axis=0)) < len(full) / 10


def test_the_cache_is_reused_and_keyed_by_the_meshs_content(cache, tmp_path):
    mesh = MODEL.package_dir / WRIST
    first = hulls.hull_mesh(mesh)
    stamp = first.stat().st_mtime_ns
    assert hulls.hull_mesh(mesh) == first and first.stat().st_mtime_ns == stamp
    copy = tmp_path / "RWristPitch.dae"
    copy.write_bytes(mesh.read_bytes().replace(b"<asset>", b"<asset><!-- edited -->", 1))
    other = hulls.hull_mesh(copy)
    assert other is not None and other != first  # another file's content, another hull
    assert not [p for p in first.parent.iterdir() if p.suffix != ".stl"]  # no temporary left behind


def test_without_a_writable_cache_the_controller_uses_the_original_meshes(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv(hulls.CACHE_ENV, str(blocker / "cache"))
    assert hulls.hull_mesh(MODEL.package_dir / WRIST) is None
    assert hulls.hull_mesh(tmp_path / "missing.dae") is None
    slow = WholeBodyController(PROFILE, MODEL)
    monkeypatch.setenv(hulls.CACHE_ENV, str(tmp_path / "cache"))
    fast = WholeBodyController(PROFILE, MODEL)
    meshes = {g.meshPath for g in fast.robot.collision_model.geometryObjects}
    assert all(m.startswith(str(tmp_path / "cache")) for m in meshes)  # every collision mesh is a hull
    assert len(os.listdir(tmp_path / "cache" / "hulls")) == len(meshes)
    originals = {g.meshPath for g in slow.robot.collision_model.geometryObjects}
    assert not any(m.startswith(str(tmp_path)) for m in originals)
    d = _directions()
    for link in PROFILE.arms["right_arm"].self_collision_links:
        a, b = slow.hull_points(link), fast.hull_points(link)
        assert len(b) <= len(a)
        assert np.max(np.abs((a @ d.T).max(0) - (b @ d.T).max(0))) < 1e-9, link
