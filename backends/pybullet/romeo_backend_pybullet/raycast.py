"""A third render path: one ray per pixel cast into open3d's RaycastingScene (Embree), colour from the hit triangle.

Why it was built. TinyRenderer rasterises on one thread and pays per covered
pixel for every triangle, the wall and floor included; the EGL plugin pays for
its fixed 1024x768 window on every frame. A ray cast pays once per pixel, on
every core. Measured side by side in ``romeo bench sim``, it does not beat the
EGL path on a 2-core machine (Embree's casts cost 150-250 ns a ray there). It
stays as the path whose rays can go exactly through the intrinsics' pixel
centres (``pixel_shift=(0, 0)``), which is how TinyRenderer was found to sample
half a pixel off them (camera.PIXEL_OFFSET); by default it samples where
TinyRenderer does, as the EGL path does.

What it draws. Every visual shape PyBullet holds for the scene's bodies, read
back with ``getVisualShapeData`` (meshes from their files, primitives
tessellated), at the pose PyBullet gives its link now; one Embree scene per
frame holds the shapes whose bounding sphere is in the view. Depth is the
hit's distance along the optical axis: each ray has unit optical-axis
component, so Embree's ``t_hit`` is that distance. Colour is the shape's
colour, or its texture sampled at the hit (the wrist fiducial), lit by the
ambient and diffuse terms the backend gives TinyRenderer; no specular term,
no shadows. Known differences from PyBullet's renderers: cylinders drawn at
their radius (PyBullet's are ~0.5 mm fatter), textures mapped exactly (
TinyRenderer maps them affinely), and one not yet explained (docs/simulation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from romeo_backend_pybullet.camera import TINY_PIXEL_SHIFT
from romeo_sdk.errors import BackendUnavailableError
from romeo_sdk.geometry import inv_T, pose_to_T
from romeo_sdk.interfaces.camera import CameraIntrinsics

CYLINDER_SEGMENTS = 24  # around a cylinder's axis: the polygon is within 0.9% of the radius
BACKGROUND = (1.0, 1.0, 1.0)  # where no ray hits between the planes: TinyRenderer's clear colour


@dataclass
class _Part:
    """One visual shape, in its link's frame (``getLinkState``'s link frame, not the inertial one)."""

    body: int
    link: int
    vertices: np.ndarray  # (n, 3)
    triangles: np.ndarray  # (m, 3) int
    rgb: np.ndarray  # (3,) in [0, 1]
    uvs: np.ndarray | None  # (m, 3, 2): texture coordinates at each triangle's corners
    texture: np.ndarray | None  # (h, w, 3) uint8
    centre: np.ndarray  # bounding sphere, for culling
    radius: float


def _primitive_mesh(p, geom: int, dims) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    import open3d as o3d

    if geom == p.GEOM_BOX:
        w, d, h = (float(x) for x in dims[:3])
        m = o3d.geometry.TriangleMesh.create_box(w, d, h)
        m.translate([-w / 2, -d / 2, -h / 2])
    elif geom == p.GEOM_SPHERE:
        m = o3d.geometry.TriangleMesh.create_sphere(float(dims[0]), resolution=CYLINDER_SEGMENTS // 2)
    elif geom == p.GEOM_CYLINDER:
        m = o3d.geometry.TriangleMesh.create_cylinder(float(dims[1]), float(dims[0]), CYLINDER_SEGMENTS)
    elif geom == p.GEOM_CAPSULE:
        r, length = float(dims[1]), float(dims[0])
        m = o3d.geometry.TriangleMesh.create_cylinder(r, length, CYLINDER_SEGMENTS)
        for z in (-length / 2, length / 2):
            m += o3d.geometry.TriangleMesh.create_sphere(r, CYLINDER_SEGMENTS // 2).translate([0, 0, z])
    else:
        raise BackendUnavailableError(f"the ray-cast renderer cannot draw PyBullet geometry type {geom}; "
                                      f"use pybullet?renderer=tiny")
    return np.asarray(m.vertices), np.asarray(m.triangles), None


def _file_mesh(path: str, scale) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    import open3d as o3d

    m = o3d.io.read_triangle_mesh(path, enable_post_processing=False)
    if len(m.triangles) == 0:
        raise BackendUnavailableError(f"the ray-cast renderer read no triangle from {path}")
    v = np.asarray(m.vertices) * np.asarray(scale[:3], float)
    f = np.asarray(m.triangles)
    uv = np.asarray(m.triangle_uvs)
    return v, f, (uv.reshape(-1, 3, 2) if len(uv) == 3 * len(f) else None)


def _load_texture(path: str) -> np.ndarray:
    import cv2

    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None:
        raise BackendUnavailableError(f"the ray-cast renderer could not read the texture {path}")
    return img[:, :, ::-1].copy()


class RaycastRenderer:
    """Renders a PyBullet client's scene by ray casting; ``textures`` maps a body to its texture's image file
    (PyBullet does not give a texture's pixels back)."""

    def __init__(self, p, textures: dict[int, str] | None = None,
                 pixel_shift: tuple[float, float] = TINY_PIXEL_SHIFT) -> None:
        self.p = p
        self._texture_files = dict(textures or {})
        self._parts: list[_Part] | None = None
        self._rays: dict[tuple, np.ndarray] = {}
        # where each pixel's ray goes, in pixels from the centre the intrinsics give it
        self.pixel_shift = pixel_shift

    # ------------------------------------------------------------ the scene
    def _load_parts(self) -> list[_Part]:
        p = self.p
        parts = []
        textures = {b: _load_texture(f) for b, f in self._texture_files.items()}
        for i in range(p.getNumBodies()):
            body = p.getBodyUniqueId(i)
            for v in p.getVisualShapeData(body):
                link, geom, dims, fname, pos, orn, rgba = v[1], v[2], v[3], v[4].decode(), v[5], v[6], v[7]
                if rgba[3] <= 0.0:
                    continue
                if geom == p.GEOM_MESH and fname:
                    verts, tris, uvs = _file_mesh(fname, dims)
                else:
                    verts, tris, uvs = _primitive_mesh(p, geom, dims)
                T = pose_to_T(pos, orn)
                verts = verts @ T[:3, :3].T + T[:3, 3]
                lo, hi = verts.min(0), verts.max(0)
                c = (lo + hi) / 2
                tex = textures.get(body)
                parts.append(_Part(body, link, verts, tris.astype(np.uint32), np.asarray(rgba[:3], float),
                                   uvs if tex is not None else None, tex, c,
                                   float(np.linalg.norm(verts - c, axis=1).max())))
        return parts

    def _poses(self, parts: list[_Part]) -> list[np.ndarray]:
        p = self.p
        by_body: dict[int, list[int]] = {}
        for part in parts:
            by_body.setdefault(part.body, []).append(part.link)
        T: dict[tuple[int, int], np.ndarray] = {}
        for body, links in by_body.items():
            if -1 in links:
                T[body, -1] = pose_to_T(*p.getBasePositionAndOrientation(body))
            moving = sorted({ln for ln in links if ln >= 0})
            if moving:
                for ln, st in zip(moving, p.getLinkStates(body, moving, computeForwardKinematics=1), strict=True):
                    T[body, ln] = pose_to_T(st[4], st[5])
        return [T[part.body, part.link] for part in parts]

    @staticmethod
    def _scene(parts: list[_Part], poses: list[np.ndarray]):
        """One Embree scene of ``parts`` at ``poses``, and the concatenated triangles' first index per part."""
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        if not parts:
            return scene, np.zeros(1, np.int64)
        V, F, first, n = [], [], [0], 0
        for part, T in zip(parts, poses, strict=True):
            V.append(part.vertices @ T[:3, :3].T + T[:3, 3])
            F.append(part.triangles + n)
            n += len(part.vertices)
            first.append(first[-1] + len(part.triangles))
        scene.add_triangles(o3d.core.Tensor(np.concatenate(V).astype(np.float32)),
                            o3d.core.Tensor(np.concatenate(F).astype(np.uint32)))
        return scene, np.asarray(first, np.int64)

    # ------------------------------------------------------------ a frame
    def _optical_rays(self, k: CameraIntrinsics) -> np.ndarray:
        """(h, w, 3) ray directions in the optical frame, with unit z (cached per intrinsics)."""
        key = (k, self.pixel_shift)
        if key not in self._rays:
            du, dv = self.pixel_shift
            u, v = np.meshgrid(np.arange(k.width) + du, np.arange(k.height) + dv)
            self._rays[key] = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)], axis=-1)
        return self._rays[key]

    def render(self, T_world_optical: np.ndarray, k: CameraIntrinsics, near: float, far: float,
               light: dict) -> tuple[np.ndarray, np.ndarray]:
        """RGB (h, w, 3) uint8 and depth (h, w) float32 along the optical axis, NaN where nothing is
        hit between ``near`` and ``far``."""
        import open3d as o3d

        if self._parts is None:
            self._parts = self._load_parts()
        poses = self._poses(self._parts)
        T_optical_world = inv_T(T_world_optical)
        seen = [(q, T) for q, T in zip(self._parts, poses, strict=True)
                if _in_view(T_optical_world @ (T @ np.append(q.centre, 1.0)), q.radius, k, far)]
        parts = [q for q, _ in seen]
        scene, first = self._scene(parts, [T for _, T in seen])

        R, o = T_world_optical[:3, :3], T_world_optical[:3, 3]
        d_world = (self._optical_rays(k).reshape(-1, 3) @ R.T).astype(np.float32)
        rays = np.empty((len(d_world), 6), np.float32)
        rays[:, :3] = o
        rays[:, 3:] = d_world
        hit = scene.cast_rays(o3d.core.Tensor(rays))
        t = hit["t_hit"].numpy()
        ok = np.isfinite(t) & (t >= near) & (t <= far)
        depth = np.where(ok, t, np.nan).astype(np.float32).reshape(k.height, k.width)
        rgb = np.empty((len(t), 3), np.float64)
        rgb[:] = BACKGROUND
        if parts and ok.any():
            prim = hit["primitive_ids"].numpy()[ok].astype(np.int64)
            part_of = np.searchsorted(first, prim, side="right") - 1
            n = hit["primitive_normals"].numpy()[ok]
            n[np.einsum("ij,ij->i", n, d_world[ok]) > 0] *= -1  # two-sided: the side the ray came from
            L = np.asarray(light["direction"], np.float32)
            lit = light["ambient"] + light["diffuse"] * np.clip(n @ (L / np.linalg.norm(L)), 0.0, None)
            base = np.stack([q.rgb for q in parts])[part_of]
            for j in np.flatnonzero([q.texture is not None and q.uvs is not None for q in parts]):
                sel = part_of == j
                if sel.any():
                    base[sel] = self._texel(parts[j], prim[sel] - first[j],
                                            hit["primitive_uvs"].numpy()[ok][sel])
            rgb[ok] = base * lit[:, None]
        rgb = np.clip(np.round(rgb * 255), 0, 255).astype(np.uint8).reshape(k.height, k.width, 3)
        return rgb, depth

    @staticmethod
    def _texel(q: _Part, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """The texture's colour (times the shape's) where rays hit triangles ``tri`` at barycentrics ``bary``."""
        corners = q.uvs[tri]  # (s, 3, 2)
        w = np.column_stack([1 - bary.sum(1), bary[:, 0], bary[:, 1]])
        tc = np.einsum("si,sij->sj", w, corners)
        th, tw = q.texture.shape[:2]
        col = np.clip((tc[:, 0] * tw).astype(int), 0, tw - 1)
        row = np.clip(((1 - tc[:, 1]) * th).astype(int), 0, th - 1)  # v grows up the image
        return q.texture[row, col] / 255.0 * q.rgb


def _in_view(c_optical: np.ndarray, radius: float, k: CameraIntrinsics, far: float) -> bool:
    """Whether a sphere (centre in the optical frame) may show in the image (a conservative frustum test)."""
    c = c_optical[:3]
    if c[2] + radius < 0 or c[2] - radius > far:
        return False
    if c[2] - radius <= 0:
        return True  # the sphere reaches behind the camera: keep it
    z = c[2]
    margin = radius / (z - radius)  # wider than the sphere's image, at any angle
    x, y = c[0] / z, c[1] / z
    x0, x1 = -k.cx / k.fx, (k.width - 1 - k.cx) / k.fx
    y0, y1 = -k.cy / k.fy, (k.height - 1 - k.cy) / k.fy
    return x0 - margin <= x <= x1 + margin and y0 - margin <= y <= y1 + margin
