"""Rendering the head camera with PyBullet (TinyRenderer or the EGL plugin), plus an SR300-like depth noise model.

Projection. The OpenGL projection is built from the profile's intrinsics
(fx and fy may differ), shifted per renderer to where that renderer samples a
pixel (``PIXEL_OFFSET``): all paths sample where TinyRenderer does, half a
pixel off the intrinsics' centres (see below).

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

from romeo_sdk.errors import BackendUnavailableError
from romeo_sdk.interfaces.camera import CameraIntrinsics
from romeo_sdk.quiet import quiet_stdout

# Where each rasteriser samples a pixel, in pixels from its corner (see projection_matrix).
# Measured against the ray caster, whose rays go through the intrinsics' pixel centres by
# construction: at OpenGL's (0.5, 0.5) the EGL plugin agrees with it to ~20 um, while
# TinyRenderer at (0.5, 0.5) sees the ray of pixel (u - 0.5, v + 0.5). The EGL path is set
# to sample where TinyRenderer does, so that both give the images the door app was tuned
# on; moving TinyRenderer onto the centres changes every frame, and waits for an
# evaluation of the doors (the ray caster's ``pixel_shift`` says where it samples).
PIXEL_OFFSET = {"tiny": (0.5, 0.5), "egl": (1.0, 0.0)}
TINY_PIXEL_SHIFT = (-0.5, 0.5)  # where TinyRenderer samples, from the intrinsics' pixel centre
RENDERERS = (*PIXEL_OFFSET, "raycast")


def load_egl(p) -> None:
    """PyBullet's EGL renderer plugin into client ``p``, which must hold no body yet (the plugin draws
    only the shapes created after it)."""
    import importlib.util

    found = importlib.util.find_spec("eglRenderer")
    with quiet_stdout(stderr=True):
        plugin = p.loadPlugin(found.origin, "_eglRendererPlugin") if found and found.origin else -1
    if plugin < 0:
        raise BackendUnavailableError(
            "pybullet's EGL renderer did not load: it needs an EGL driver (Mesa's libegl1 and "
            "libgl1-mesa-dri, which scripts/bootstrap.sh installs); or use pybullet?renderer=tiny")


# optical frame (x right, y down, z forward) -> OpenGL eye frame (x right, y up, z back)
_OPTICAL_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def projection_matrix(k: CameraIntrinsics, near: float, far: float,
                      offset: tuple[float, float] = (0.5, 0.5)) -> list[float]:
    """Column-major OpenGL projection for pinhole intrinsics (pixel centres at integers).

    ``offset`` is where the renderer samples a pixel, in pixels from its corner: with the
    true one, pixel (u, v) sees the ray the intrinsics give it (see ``PIXEL_OFFSET``).
    """
    W, H = k.width, k.height
    P = np.zeros((4, 4))
    P[0, 0] = 2 * k.fx / W
    P[1, 1] = 2 * k.fy / H
    P[0, 2] = 1 - 2 * (k.cx + offset[0]) / W
    P[1, 2] = 2 * (k.cy + offset[1]) / H - 1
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
    """The noise model above, in place on one float32 copy: at VGA it cost more than a render
    did, in temporaries. The draws (one normal and one uniform per pixel) and the float32
    arithmetic are those of the model as first written, so a seed gives the same frames."""
    d = depth.astype(np.float32, copy=True)
    with np.errstate(invalid="ignore"):
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
    if rng is None:
        return d
    z = np.nan_to_num(d, nan=0.0)
    sigma = noise.get("k", 0.0) * z
    sigma *= z
    g = rng.standard_normal(d.shape).astype(np.float32)
    g *= sigma
    d += g
    jump = noise.get("edge_jump", 0.0)
    if jump > 0:
        pad = np.pad(np.nan_to_num(depth, nan=10.0), 1, mode="edge")
        c = pad[1:-1, 1:-1]
        edge = np.abs(c - pad[:-2, 1:-1]) > jump
        for n in (pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]):
            edge |= np.abs(c - n) > jump
        edge &= rng.random(d.shape) < noise.get("edge_dropout", 0.0)
        d[edge] = np.nan
    q = noise.get("quantum", 0.0)
    if q > 0:
        d /= q
        np.round(d, out=d)
        d *= q
    with np.errstate(invalid="ignore"):
        d[(d < k.min_range) | (d > k.max_range)] = np.nan
    return d
