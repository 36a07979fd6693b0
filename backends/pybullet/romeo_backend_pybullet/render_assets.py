"""Light render meshes for the robot, derived at run time from the installed URDF.

TinyRenderer's cost grows with triangles, and ROMEO's visual meshes carry about
a million of them (the hand alone 32k), which made a QVGA RGB-D frame cost
~30 ms. We decimate each visual mesh once (pycollada reads the .dae, open3d's
quadric decimation simplifies it) and write a derived URDF whose visuals point
at the light meshes and whose collisions stay the original ones. Everything is
cached under ``~/.cache/romeo_sdk`` keyed by the URDF's content; nothing from
the model package is vendored.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

CACHE_VERSION = "1"


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "romeo_sdk"


def _resolve(uri: str, package_dir: Path) -> Path:
    if uri.startswith("package://"):
        return package_dir / uri[len("package://"):]
    return Path(uri)


def _read_dae_triangles(path: Path) -> np.ndarray:
    """All triangles of a Collada file with its scene-graph transforms applied, (N, 3, 3)."""
    import collada  # pycollada

    doc = collada.Collada(str(path), ignore=[collada.common.DaeUnsupportedError,
                                            collada.common.DaeBrokenRefError])
    tris = []
    unit = float(doc.assetInfo.unitmeter or 1.0)
    for geom in doc.scene.objects("geometry"):
        for prim in geom.primitives():
            if hasattr(prim, "vertex_index") and prim.vertex_index is not None:
                idx = np.asarray(prim.vertex_index)
                if idx.ndim == 2 and idx.shape[1] == 3:
                    tris.append(np.asarray(prim.vertex)[idx])
    if not tris:
        return np.zeros((0, 3, 3))
    return np.concatenate(tris) * unit


def _decimate_to_obj(src: Path, dst: Path) -> None:
    import open3d as o3d

    tris = _read_dae_triangles(src)
    verts = tris.reshape(-1, 3)
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(verts),
        o3d.utility.Vector3iVector(np.arange(len(verts)).reshape(-1, 3)),
    )
    mesh = mesh.merge_close_vertices(1e-6)
    mesh.remove_degenerate_triangles()
    n = len(mesh.triangles)
    target = int(np.clip(n / 25, 150, 1200))
    if n > target:
        mesh = mesh.simplify_quadric_decimation(target)
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.triangles) + 1
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in v]
    lines += [f"f {a} {b} {c}" for a, b, c in f]
    tmp = dst.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(dst)


def mesh_obj(vertices, indices, normals=None, uvs=None) -> Path:
    """An OBJ file holding an inline mesh (cached by content), for renderers that load meshes from files only.

    PyBullet's EGL plugin cannot convert a visual shape given as vertex arrays (it
    reports "issue extracting mesh" and the process crashes at the body's creation),
    so on that path every inline mesh goes through a file.
    """
    v = np.asarray(vertices, float).reshape(-1, 3).tolist()
    f = (np.asarray(indices, int).reshape(-1, 3) + 1).tolist()
    lines = [f"v {a!r} {b!r} {c!r}" for a, b, c in v]
    if uvs is not None:
        lines += [f"vt {a!r} {b!r}" for a, b in np.asarray(uvs, float).reshape(-1, 2).tolist()]
    if normals is not None:
        lines += [f"vn {a!r} {b!r} {c!r}" for a, b, c in np.asarray(normals, float).reshape(-1, 3).tolist()]
    if uvs is not None and normals is not None:
        lines += ["f " + " ".join(f"{i}/{i}/{i}" for i in t) for t in f]
    elif normals is not None:
        lines += ["f " + " ".join(f"{i}//{i}" for i in t) for t in f]
    elif uvs is not None:
        lines += ["f " + " ".join(f"{i}/{i}" for i in t) for t in f]
    else:
        lines += ["f " + " ".join(str(i) for i in t) for t in f]
    text = "\n".join(lines) + "\n"
    dst = cache_root() / "meshes" / (hashlib.sha256(text.encode()).hexdigest()[:20] + ".obj")
    if not dst.is_file():
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(dst)
    return dst


def render_urdf(urdf_path: Path, package_dir: Path, progress: bool = True, frozen: tuple[str, ...] = ()) -> Path:
    """Path of a derived URDF with light visual meshes, and the ``frozen`` joints made fixed (at 0)
    (built on first use, then cached)."""
    text = urdf_path.read_bytes()
    key = hashlib.sha256(text + CACHE_VERSION.encode() + ",".join(sorted(frozen)).encode()).hexdigest()[:16]
    out_dir = cache_root() / f"render-{urdf_path.stem}-{key}"
    out_urdf = out_dir / urdf_path.name
    if out_urdf.is_file():
        return out_urdf
    out_dir.mkdir(parents=True, exist_ok=True)
    root = ET.fromstring(text)
    visual_meshes = sorted({m.get("filename") for v in root.iter("visual") for m in v.iter("mesh")})
    light: dict[str, Path] = {}
    for i, uri in enumerate(visual_meshes):
        src = _resolve(uri, package_dir)
        dst = out_dir / (re.sub(r"[^A-Za-z0-9_.-]", "_", Path(uri).stem) + ".obj")
        if progress:
            print(f"\r[romeo] building light render meshes (once): {i + 1}/{len(visual_meshes)}",
                  end="", file=sys.stderr, flush=True)
        if not dst.is_file():
            _decimate_to_obj(src, dst)
        light[uri] = dst
    if progress:
        print(file=sys.stderr)
    joints = {j.get("name"): j for j in root.iter("joint")}
    for name in frozen:
        if name not in joints:
            raise ValueError(f"{urdf_path.name} has no joint {name!r} to hold rigid")
        joints[name].set("type", "fixed")
    for tag in ("visual", "collision"):
        for el in root.iter(tag):
            for m in el.iter("mesh"):
                uri = m.get("filename")
                m.set("filename", str(light[uri] if tag == "visual" else _resolve(uri, package_dir)))
    tmp = out_urdf.with_suffix(".tmp")
    tmp.write_bytes(ET.tostring(root))
    tmp.replace(out_urdf)
    return out_urdf
