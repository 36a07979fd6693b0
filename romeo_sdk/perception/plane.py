"""Finding the door plane in an organised depth image.

Why not RANSAC on every pixel: a 640x480 cloud through open3d's RANSAC costs
~250 ms. The door is large, so a strided sample (every 8th pixel at VGA, a few
thousand points) finds it as well; a least-squares refit on a denser sample
then gives the normal to a small fraction of a degree. While tracking, the last
frame's plane seeds the inlier set and RANSAC is skipped altogether.
"""

from __future__ import annotations

import math

import numpy as np

from romeo_sdk.interfaces.camera import CameraIntrinsics
from romeo_sdk.perception.depth import ray_grid
from romeo_sdk.perception.estimate import DoorPlane

MAX_PLANES = 3  # planes tried before giving up (floor, wall, ...)


def sample_points(depth: np.ndarray, k: CameraIntrinsics, stride: int) -> np.ndarray:
    """Valid 3D points of every ``stride``-th pixel, camera frame (N, 3)."""
    X, Y = ray_grid(k)
    z = depth[::stride, ::stride]
    ok = np.isfinite(z)
    zz = z[ok].astype(np.float64)
    return np.column_stack([X[::stride, ::stride][ok] * zz, Y[::stride, ::stride][ok] * zz, zz])


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares plane (unit normal toward the camera, d, rms) through points."""
    c = points.mean(axis=0)
    q = points - c
    w, v = np.linalg.eigh(q.T @ q)
    n = v[:, 0]
    d = -float(n @ c)
    if d < 0:  # the camera (origin) must be on the positive side
        n, d = -n, -d
    rms = math.sqrt(max(float(w[0]), 0.0) / len(points))
    return n, d, rms


def refine(points: np.ndarray, n: np.ndarray, d: float, threshold: float, rounds: int = 2
           ) -> DoorPlane | None:
    """Re-fit a plane on the points within ``threshold`` of it, a few times."""
    for _ in range(rounds):
        inl = np.abs(points @ n + d) < threshold
        if inl.sum() < 10:
            return None
        n, d, rms = fit_plane(points[inl])
    inl = np.abs(points @ n + d) < threshold
    return DoorPlane(n, d, int(inl.sum()), rms)


def ransac_planes(points: np.ndarray, threshold: float, iterations: int, seed: int):
    """Planes by decreasing support, via open3d (seeded, so runs are reproducible)."""
    import open3d as o3d

    rest = points
    for _ in range(MAX_PLANES):
        if len(rest) < 50:
            return
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest))
        o3d.utility.random.seed(seed)
        model, inliers = pc.segment_plane(threshold, 3, iterations)
        if len(inliers) < 3:
            return
        n = np.asarray(model[:3], dtype=np.float64)
        norm = np.linalg.norm(n)
        if not np.isfinite(norm) or norm == 0:
            return
        n, d = n / norm, float(model[3]) / norm
        if d < 0:
            n, d = -n, -d
        yield n, d, len(inliers)
        keep = np.ones(len(rest), bool)
        keep[np.asarray(inliers)] = False
        rest = rest[keep]


def is_vertical(n: np.ndarray, up: np.ndarray | None, max_tilt_deg: float) -> bool:
    """A door's normal is horizontal: within ``max_tilt_deg`` of perpendicular to up."""
    if up is None:
        return True
    return abs(float(n @ up)) <= math.sin(math.radians(max_tilt_deg))


def viewing_angle_deg(plane: DoorPlane, points: np.ndarray) -> float:
    """Angle between the plane normal and the ray to its inliers' centroid (90 = edge-on)."""
    inl = np.abs(plane.height(points)) < 0.02
    c = points[inl].mean(axis=0) if inl.any() else points.mean(axis=0)
    ray = c / np.linalg.norm(c)
    return math.degrees(math.acos(min(1.0, abs(float(ray @ plane.normal)))))
