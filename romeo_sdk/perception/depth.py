"""The organised depth image as geometry: rays per pixel, checked input, strided views.

Why organised: a depth image already is a grid of rays, so the height of every
pixel above a plane is ``depth * (n . ray) + d``: three multiply-adds per pixel,
no point cloud, no k-d tree. Everything downstream works on such maps.
"""

from __future__ import annotations

import warnings
from functools import lru_cache

import numpy as np

from romeo_sdk.errors import PerceptionInputError
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame


@lru_cache(maxsize=8)
def ray_grid(k: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """x/z and y/z of every pixel's ray (float32 HxW each); z/z = 1."""
    u = (np.arange(k.width, dtype=np.float64) - k.cx) / k.fx
    v = (np.arange(k.height, dtype=np.float64) - k.cy) / k.fy
    X = np.broadcast_to(u[None, :], (k.height, k.width)).astype(np.float32)
    Y = np.broadcast_to(v[:, None], (k.height, k.width)).astype(np.float32)
    X.setflags(write=False)
    Y.setflags(write=False)
    return X, Y


def check_frame(frame: RGBDFrame) -> np.ndarray:
    """The frame's depth as float32, after checks a caller can act on.

    RGBDFrame already checks its own shapes; this also covers frames built by
    other code (replays, tests) and intrinsics that make no sense.
    """
    k = frame.intrinsics
    depth = np.asarray(frame.depth)
    if depth.ndim != 2 or depth.size == 0:
        raise PerceptionInputError(f"depth must be a non-empty HxW image, got shape {depth.shape}")
    if depth.shape != (k.height, k.width):
        raise PerceptionInputError(
            f"depth is {depth.shape[1]}x{depth.shape[0]} but the intrinsics say {k.width}x{k.height}; "
            "pass the intrinsics of the resolution the frame was captured at (CameraIntrinsics.scaled)")
    vals = (k.fx, k.fy, k.cx, k.cy)
    if not all(np.isfinite(vals)) or k.fx <= 0 or k.fy <= 0:
        raise PerceptionInputError(f"intrinsics are not usable: fx={k.fx} fy={k.fy} cx={k.cx} cy={k.cy}")
    if not (-0.5 * k.width < k.cx < 1.5 * k.width and -0.5 * k.height < k.cy < 1.5 * k.height):
        raise PerceptionInputError(
            f"principal point ({k.cx:.1f}, {k.cy:.1f}) is far outside the {k.width}x{k.height} image: "
            "the intrinsics do not belong to this image")
    if depth.dtype != np.float32:
        if not np.issubdtype(depth.dtype, np.floating):
            raise PerceptionInputError(
                f"depth must be metres as floats (NaN = invalid), got {depth.dtype}; "
                "convert 16UC1 millimetres with depth.astype(np.float32) / 1000 and 0 -> NaN")
        depth = depth.astype(np.float32)
    # zero, negative or infinite ranges are invalid returns, as NaN is (checked cheaply first)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN frames are legitimate input
        lo, hi = np.nanmin(depth), np.nanmax(depth)
    if lo <= 0 or hi == np.inf:
        depth = np.where((depth > 0) & (depth < np.inf), depth, np.float32(np.nan)).astype(np.float32)
    return depth


def project(points: np.ndarray, k: CameraIntrinsics) -> np.ndarray:
    """Pixel coordinates (N, 2: u, v) of camera-frame points."""
    z = points[:, 2]
    return np.column_stack([k.fx * points[:, 0] / z + k.cx, k.fy * points[:, 1] / z + k.cy])
