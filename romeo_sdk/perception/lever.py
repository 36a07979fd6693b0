"""Fitting a lever handle to the points that protrude from a door plane.

Model. A lever is a grip of radius r running parallel to the door at a
stand-off, from an axis end (where a rose, a shaft or a hub joins it to the
door) to a free end. The rotation axis is the door normal through the centre of
the axis end. Only the front of the grip is visible, so:

- the grip's width is measured perpendicular to both the lever and the viewing
  ray, where a cylinder's silhouette is exactly 2r whatever the view angle;
- each visible point is pushed back along its ray by the depth of a circle of
  radius r at its lateral offset, which puts it on the grip axis (the centroid
  of the visible points sits ~pi r / 4 in front of it);
- the axis end is told apart from the free end by the structure behind it: a
  rose or shaft (points between the door and the grip) and a wider hub. The
  axis lies half the end's width inside the end, on the grip axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from romeo_sdk.interfaces.camera import CameraIntrinsics
from romeo_sdk.perception.depth import ray_grid
from romeo_sdk.perception.estimate import DoorPlane


@dataclass(frozen=True)
class LeverLimits:
    # m, axis to free end: what a door lever can physically be (a short one still spans a hand's
    # grip, about 4 cm; a long one stays within a door's inset), not the range of the handles at hand
    length_min: float = 0.04
    length_max: float = 0.20
    extent_max: float = 0.26  # m, whole cluster along its major axis
    width_max: float = 0.05  # m, a grip (or its hub) is narrower than this
    elongation_min: float = 2.2  # major extent over grip width
    min_points: int = 25  # full-resolution pixels
    height_spread: float = 0.025  # m, of the heights along the grip's middle


@dataclass
class LeverFit:
    origin: np.ndarray  # rotation axis at the door face, camera frame
    x: np.ndarray  # unit, along the lever toward its free end, in the door plane
    length: float
    standoff: float
    radius: float
    end_score: float  # >0: evidence for the chosen axis end (0 = a coin toss)
    points: int
    extent: float
    width: float


def plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _q(x: np.ndarray, p: float) -> float:
    return float(np.percentile(x, p)) if len(x) else 0.0


def shape_of(P: np.ndarray, plane: DoorPlane) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Major in-plane direction, feet centroid, extent along it, and width across it."""
    Q = plane.project(P)
    c = Q.mean(axis=0)
    e1, e2 = plane_basis(plane.normal)
    uv = np.column_stack([(Q - c) @ e1, (Q - c) @ e2])
    _, v = np.linalg.eigh(uv.T @ uv)
    major = v[:, 1]
    u = major[0] * e1 + major[1] * e2
    s = (Q - c) @ u
    t = (Q - c) @ np.cross(plane.normal, u)
    return u, c, _q(s, 99.5) - _q(s, 0.5), _q(t, 95) - _q(t, 5)


def fit_lever(P: np.ndarray, H: np.ndarray, plane: DoorPlane, k: CameraIntrinsics,
              low_points: np.ndarray, limits: LeverLimits, axis_hint: np.ndarray | None = None,
              u_hint: np.ndarray | None = None, pixel_step: int = 1) -> LeverFit | str:
    """Fit the lever model to a cluster; a string says why the cluster is not a handle.

    ``low_points`` are points of the surrounding region that protrude less than
    the grip (candidates for a rose or shaft). ``axis_hint`` (camera frame)
    decides the axis end when tracking (and then a stubby, partly hidden lever is
    accepted: the track says what it is); ``u_hint`` fixes the lever direction;
    ``pixel_step`` is the sampling stride of the points.
    """
    if len(P) < max(8, limits.min_points // (pixel_step * pixel_step)):
        return f"too few points ({len(P)})"
    n = plane.normal
    u, c, extent, _ = shape_of(P, plane)
    if u_hint is not None:
        u = u_hint - n * (u_hint @ n)
        u /= np.linalg.norm(u)
    if extent > limits.extent_max:
        return f"too long ({100 * extent:.0f} cm)"
    Q = plane.project(P)
    w_in = np.cross(n, u)
    s = (Q - c) @ u
    # width perpendicular to lever and view: the silhouette of a cylinder is 2r from any side
    ray_c = P.mean(axis=0)
    ray_c /= np.linalg.norm(ray_c)
    wp = np.cross(u, ray_c)
    wn = np.linalg.norm(wp)
    if wn < 0.2:  # looking along the lever: no width to measure
        return "seen end-on"
    wp /= wn
    tp = P @ wp
    s_lo, s_hi = _q(s, 0.5), _q(s, 99.5)
    mid = (s > s_lo + 0.3 * (s_hi - s_lo)) & (s < s_hi - 0.3 * (s_hi - s_lo))
    if mid.sum() < 8:
        mid = np.ones(len(s), bool)
    z_mid = float(np.median(P[mid, 2]))
    pix = pixel_step * z_mid / k.fx  # metres per (sampled) pixel at the grip
    width = _q(tp[mid], 97) - _q(tp[mid], 3) + pix  # the outermost pixel centres lie half a pixel in
    if width > limits.width_max:
        return f"too wide ({100 * width:.1f} cm)"
    if axis_hint is None and extent / max(width, 1e-3) < limits.elongation_min:
        return f"not elongated ({extent / max(width, 1e-3):.1f}:1)"
    r = float(np.clip(width / 2, 0.004, 0.025))
    # a grip runs parallel to the door: along its middle the heights span about its diameter,
    # where a strip of floor or a slanted board in the band spans the whole band
    spread = _q(H[mid], 90) - _q(H[mid], 10)
    if spread > max(limits.height_spread, 3 * r):
        return f"not parallel to the door (heights spread {100 * spread:.1f} cm)"
    # push the visible points back onto the grip axis
    t_mid = float(np.median(tp[mid]))
    dl = np.clip(tp - t_mid, -r, r)
    rays = P / np.linalg.norm(P, axis=1, keepdims=True)
    A = P + rays * np.sqrt(np.maximum(r * r - dl * dl, 0.0))[:, None] - np.outer(dl, wp)
    g0 = np.median(A[mid], axis=0)  # a point on the grip axis
    standoff = float(plane.height(g0[None])[0])
    g_foot = g0 - standoff * n
    # the two ends: hub width and the structure behind them (rose, shaft)
    ends = []
    in_band = H >= standoff - r  # the grip and its hub, not the shaft below them
    for s_end, inward in ((s_lo, 1.0), (s_hi, -1.0)):
        win = ((s - s_end) * inward < max(0.015, 2.5 * r)) & in_band
        w_end = (_q(tp[win], 97) - _q(tp[win], 3) + pix) if win.sum() >= 4 else width
        ends.append((s_end, inward, max(w_end, width), int(win.sum())))
    if len(low_points):
        QL = plane.project(low_points)
        sl, tl = (QL - c) @ u, (QL - c) @ w_in
        near_line = np.abs(tl - (g_foot - c) @ w_in) < 0.035
        n_low = [int(np.sum(near_line & (np.abs(sl - e[0]) < 0.03))) for e in ends]
    else:
        n_low = [0, 0]
    lo, hi = ends
    if axis_hint is not None:
        sa = float((axis_hint - c) @ u)
        pick = 0 if abs(sa - lo[0]) <= abs(sa - hi[0]) else 1
        score = 1.0
    else:
        z_low = (n_low[0] - n_low[1]) / (n_low[0] + n_low[1] + 10.0)
        z_width = (lo[2] - hi[2]) / max(lo[2], hi[2])
        total = z_low + 2.0 * z_width
        pick = 0 if total >= 0 else 1
        score = abs(total)
    s_end, inward, w_end, _ = ends[pick]
    s_free = ends[1 - pick][0]
    s_axis = s_end + inward * w_end / 2
    length = abs(s_free - s_axis)
    # while tracking, a lever cut short by a hand is still this lever (the caller keeps its length)
    if not (axis_hint is not None and length < limits.length_max) and \
            not limits.length_min - 0.01 <= length <= limits.length_max + 0.01:
        return (f"lever length out of range ({100 * length:.1f} cm, not "
                f"{100 * limits.length_min:.0f}-{100 * limits.length_max:.0f})")
    x = u * inward
    origin = g_foot + ((c + s_axis * u) - g_foot) @ u * u
    return LeverFit(origin, x, length, standoff, r, score, len(P), extent, width)


def heights(depth: np.ndarray, k: CameraIntrinsics, plane: DoorPlane, rows: slice, cols: slice,
            step: int = 1) -> np.ndarray:
    """Height above the plane of every pixel of a window (NaN where depth is invalid)."""
    X, Y = ray_grid(k)
    n = plane.normal.astype(np.float32)
    Xw, Yw = X[rows, cols][::step, ::step], Y[rows, cols][::step, ::step]
    z = depth[rows, cols][::step, ::step]
    return z * (n[0] * Xw + n[1] * Yw + n[2]) + np.float32(plane.d)
