"""Finding the door plane in an organised depth image.

Why not RANSAC on every pixel: a 640x480 cloud through RANSAC costs ~250 ms
(open3d's, measured). The door is large, so a strided sample (every 8th pixel at VGA, a few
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


def ransac_plane(points: np.ndarray, threshold: float, iterations: int, rng: np.random.Generator,
                 probability: float = 0.99999999, batch: int = 32) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The best plane through 3 sampled points: (unit normal, d, inlier mask), or ``None``.

    Why not open3d's ``segment_plane``: open3d 0.20 runs its hypotheses on a
    thread pool that shares one generator, and with the machine busy the same
    seeded call on the same cloud returned different planes (4 answers in 30
    calls on a recorded door frame, with ``OMP_NUM_THREADS=1`` too), which
    made replays of a recording depart at random. Here every draw comes from
    ``rng`` in a fixed order and a tie goes to the first hypothesis drawn, so
    the answer depends only on the points and the generator's state.

    Hypotheses are scored ``batch`` at a time, and the search stops, as
    open3d's did, once a better plane is unlikely (RANSAC's usual bound for
    ``probability`` with the best inlier share so far); that bound depends
    only on the scores, so stopping is as repeatable as the rest.
    """
    n = len(points)
    if n < 3 or iterations < 1:
        return None
    best_count, best_nd = 0, None
    needed, drawn = iterations, 0
    log_miss = math.log(max(1.0 - probability, 1e-300))
    while drawn < min(iterations, needed):
        k = min(batch, iterations - drawn)
        a, b, c = (points[i] for i in rng.integers(0, n, size=(3, k)))
        drawn += k
        normals = np.cross(b - a, c - a)
        norm = np.linalg.norm(normals, axis=1)
        ok = norm > 1e-12  # collinear or repeated samples make no plane
        if not ok.any():
            continue
        normals = normals[ok] / norm[ok, None]
        d = -np.einsum("ij,ij->i", normals, a[ok])
        counts = np.count_nonzero(np.abs(points @ normals.T + d) < threshold, axis=0)
        j = int(np.argmax(counts))
        if counts[j] > best_count:
            best_count, best_nd = int(counts[j]), (normals[j], float(d[j]))
            share = best_count / n
            needed = drawn if share >= 1.0 else math.ceil(log_miss / math.log1p(-share**3))
    if best_nd is None:
        return None
    normal, d = best_nd
    return normal, d, np.abs(points @ normal + d) < threshold


def ransac_planes(points: np.ndarray, threshold: float, iterations: int, seed: int):
    """Planes by decreasing support: (unit normal toward the camera, d, inlier count).

    Each plane is the least-squares fit to its RANSAC inliers, whose points are
    then set aside for the next. The generator is seeded per plane from
    ``seed``, so a plane's answer does not depend on how many were tried before.
    """
    rest = points
    for k in range(MAX_PLANES):
        if len(rest) < 50:
            return
        found = ransac_plane(rest, threshold, iterations, np.random.default_rng([seed, k]))
        if found is None:
            return
        inliers = found[2]
        count = int(np.count_nonzero(inliers))
        if count < 3:
            return
        n, d, _ = fit_plane(rest[inliers])
        yield n, d, count
        rest = rest[~inliers]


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
