"""Rendering the head camera with PyBullet's TinyRenderer, plus an SR300-like depth noise model.

Projection. The OpenGL projection is built from the profile's intrinsics
(fx and fy may differ), so rendered pixels obey exactly the pinhole model
``CameraIntrinsics`` reports.

Depth noise (documented model, all parameters in the profile's
``cameras.<name>.noise``):
- range clipping: returns nearer than ``min_range`` or further than
  ``max_range``, and pixels that hit nothing, are NaN;
- axial noise: Gaussian with sigma = k * z^2 (structured-light error grows
  with the square of the distance);
- edge dropouts: where a pixel's depth differs from a 4-neighbour's by more
  than ``edge_jump``, it is NaN with probability ``edge_dropout``;
- quantisation to ``quantum`` metres.
The noise generator is seeded from the backend seed, so a run is reproducible.
"""

from __future__ import annotations

import numpy as np

from romeo_sdk.interfaces.camera import CameraIntrinsics

# optical frame (x right, y down, z forward) -> OpenGL eye frame (x right, y up, z back)
_OPTICAL_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def projection_matrix(k: CameraIntrinsics, near: float, far: float) -> list[float]:
    """Column-major OpenGL projection for pinhole intrinsics (pixel centres at integers)."""
    W, H = k.width, k.height
    P = np.zeros((4, 4))
    P[0, 0] = 2 * k.fx / W
    P[1, 1] = 2 * k.fy / H
    P[0, 2] = 1 - 2 * (k.cx + 0.5) / W
    P[1, 2] = 2 * (k.cy + 0.5) / H - 1
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2 * far * near / (far - near)
    P[3, 2] = -1
    return P.T.reshape(-1).tolist()


def view_matrix(T_world_optical: np.ndarray) -> list[float]:
    T_world_gl = T_world_optical @ _OPTICAL_TO_GL
    R, t = T_world_gl[:3, :3], T_world_gl[:3, 3]
    V = np.eye(4)
    V[:3, :3] = R.T
    V[:3, 3] = -R.T @ t
    return V.T.reshape(-1).tolist()


def zbuffer_to_depth(zbuf: np.ndarray, near: float, far: float) -> np.ndarray:
    z = far * near / (far - (far - near) * zbuf)
    z[zbuf >= 1.0 - 1e-7] = np.nan
    return z.astype(np.float32)


def apply_noise(depth: np.ndarray, k: CameraIntrinsics, noise: dict[str, float],
                rng: np.random.Generator | None) -> np.ndarray:
    d = depth.astype(np.float32, copy=True)
    with np.errstate(invalid="ignore"):
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
    if rng is None:
        return d
    z = np.nan_to_num(d, nan=0.0)
    sigma = noise.get("k", 0.0) * z * z
    d = d + (rng.standard_normal(d.shape).astype(np.float32) * sigma.astype(np.float32))
    jump = noise.get("edge_jump", 0.0)
    if jump > 0:
        pad = np.pad(np.nan_to_num(depth, nan=10.0), 1, mode="edge")
        c = pad[1:-1, 1:-1]
        diff = np.maximum.reduce([np.abs(c - pad[:-2, 1:-1]), np.abs(c - pad[2:, 1:-1]),
                                  np.abs(c - pad[1:-1, :-2]), np.abs(c - pad[1:-1, 2:])])
        drop = (diff > jump) & (rng.random(d.shape) < noise.get("edge_dropout", 0.0))
        d[drop] = np.nan
    q = noise.get("quantum", 0.0)
    if q > 0:
        d = (np.round(d / q) * q).astype(np.float32)
    with np.errstate(invalid="ignore"):
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
    return d
