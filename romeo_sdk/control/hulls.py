"""Convex collision meshes for the QP's self-collision links, computed once and cached on disk.

Why: the QP keeps links apart with GJK distances on convex hulls, and building
those hulls from the URDF's Collada collision meshes (up to 5000 vertices each,
parsed as XML) took 0.2 s every time a controller was made: most of a replay's
start-up, and again in every evaluation episode. The hull of a mesh is the same
polytope as the hull the QP built from the whole mesh, so distances do not
change; loading it takes a fraction of the time, and GJK has fewer points to
visit.

The cache is keyed by the mesh file's content, so a changed model never reuses
a stale hull. Files are written atomically (several evaluation workers may
create the same hull at once). If the cache cannot be written, the original
mesh is used: slower, never wrong.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

CACHE_ENV = "ROMEO_SDK_CACHE_DIR"
_VERSION = b"hull-v1"  # part of every key: bump it when the way hulls are made changes


def cache_dir() -> Path:
    """``$ROMEO_SDK_CACHE_DIR``, else ``$XDG_CACHE_HOME/romeo_sdk``, else ``~/.cache/romeo_sdk``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "romeo_sdk"


def hull_mesh(mesh: Path) -> Path | None:
    """An STL of ``mesh``'s convex hull (its own frame and units), or ``None`` if none can be made."""
    try:
        data = mesh.read_bytes()
    except OSError:
        return None
    key = hashlib.sha256(_VERSION + data).hexdigest()[:16]
    out = cache_dir() / "hulls" / f"{mesh.stem}-{key}.stl"
    if out.is_file():
        return out
    try:
        vertices = _vertices(mesh)
        _write_hull(vertices, out)
    except Exception:  # an unreadable mesh or an unwritable cache: the caller keeps the original mesh
        return None
    return out


def _vertices(mesh: Path) -> np.ndarray:
    import coal  # the mesh loader pinocchio itself uses, so the vertices are the ones the QP would see

    bvh = coal.MeshLoader().load(str(mesh), np.ones(3))
    v = np.asarray(bvh.vertices(), float)
    if len(v) < 4:
        raise ValueError(f"{mesh} has {len(v)} vertices, too few for a hull")
    return v


def _write_hull(vertices: np.ndarray, out: Path) -> None:
    import open3d as o3d

    hull, _ = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(vertices)).compute_convex_hull()
    hull.compute_triangle_normals()  # STL stores a normal per facet; open3d refuses to write without them
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".stl", dir=out.parent)
    os.close(fd)
    try:
        if not o3d.io.write_triangle_mesh(tmp, hull, write_ascii=False):
            raise OSError(f"open3d could not write {tmp}")
        os.replace(tmp, out)  # atomic: a concurrent reader sees no file or a whole one
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
