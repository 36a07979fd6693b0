"""Analytic depth images (ray-cast planes, capped cylinders and boxes) with known answers.

Everything is in the camera's optical frame (x right, y down, z forward).
Handle frames follow the localizer's convention: origin on the rotation axis at
the door face, x along the lever to its free end, z the door normal toward the
camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from romeo_sdk.geometry import make_T, rot_x, rot_y, rot_z
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame

VGA = CameraIntrinsics(640, 480, 443.0, 461.0, 319.5, 239.5, 0.2, 2.0)
# the camera looking horizontally: base x forward = optical z, base y left = -optical x, base z up = -optical y
T_BASE_CAMERA = make_T(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.1, 0.0, 1.4])


@dataclass
class Plane:
    n: np.ndarray  # unit normal
    d: float  # n.p + d = 0


@dataclass
class Cylinder:
    c: np.ndarray  # centre
    a: np.ndarray  # unit axis
    r: float
    half: float  # half length (capped)


@dataclass
class Box:
    c: np.ndarray
    R: np.ndarray  # box axes as columns
    half: np.ndarray


def _rays(k: CameraIntrinsics) -> np.ndarray:
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    return np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, float)], axis=-1)


def _hit_plane(r, p: Plane):
    den = r @ p.n
    with np.errstate(divide="ignore", invalid="ignore"):
        z = -p.d / den
    z[~np.isfinite(z) | (z <= 0)] = np.inf
    return z


def _hit_cylinder(r, c: Cylinder):
    # |(z r - c) x a|^2 = r^2  ->  quadratic in z
    ra = np.cross(r, c.a)
    ca = np.cross(c.c, c.a)
    A = np.sum(ra * ra, -1)
    B = -2 * np.sum(ra * ca, -1)
    C = float(ca @ ca) - c.r**2
    disc = B * B - 4 * A * C
    z = np.full(r.shape[:2], np.inf)
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0))
    for zz in ((-B - sq) / (2 * A), (-B + sq) / (2 * A)):
        s = (zz[..., None] * r - c.c) @ c.a
        good = ok & (zz > 0) & (np.abs(s) <= c.half)
        z = np.where(good & (zz < z), zz, z)
    for sign in (-1, 1):  # caps
        cap = Plane(c.a, -float(c.a @ (c.c + sign * c.half * c.a)))
        zz = _hit_plane(r, cap)
        p = zz[..., None] * r - (c.c + sign * c.half * c.a)
        with np.errstate(invalid="ignore"):
            inside = np.sum(p * p, -1) <= c.r**2
        z = np.where(inside & (zz < z), zz, z)
    return z


def _hit_box(r, b: Box):
    o = -b.c @ b.R  # camera origin in box coordinates
    d = r @ b.R
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-b.half - o) / d
        t2 = (b.half - o) / d
    tmin = np.nanmax(np.minimum(t1, t2), -1)
    tmax = np.nanmin(np.maximum(t1, t2), -1)
    z = np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)
    return z


def render(shapes, k: CameraIntrinsics = VGA, noise: float = 0.0, seed: int = 0,
           T_base_camera: np.ndarray = T_BASE_CAMERA, stamp: float = 0.0, frame_id: int = 0) -> RGBDFrame:
    r = _rays(k)
    z = np.full((k.height, k.width), np.inf)
    for s in shapes:
        hit = {Plane: _hit_plane, Cylinder: _hit_cylinder, Box: _hit_box}[type(s)](r, s)
        z = np.minimum(z, hit)
    if noise > 0:
        hit = np.isfinite(z)
        z[hit] += np.random.default_rng(seed).normal(0, noise, z.shape)[hit] * z[hit] ** 2
    z[~np.isfinite(z) | (z < k.min_range) | (z > k.max_range)] = np.nan
    rgb = np.full((k.height, k.width, 3), 128, np.uint8)
    return RGBDFrame(rgb, z.astype(np.float32), stamp, frame_id, k, T_base_camera)


def door_pose(distance: float = 0.9, yaw_deg: float = 0.0, pitch_deg: float = 0.0,
              offset=(0.0, 0.0)) -> np.ndarray:
    """T_camera_door: a door frame whose z faces the camera, its origin ``distance`` ahead."""
    R = rot_y(math.radians(yaw_deg)) @ rot_x(math.radians(pitch_deg)) @ rot_x(math.pi)  # z toward camera
    return make_T(R, [offset[0], offset[1], distance])


def lever_scene(T_camera_door: np.ndarray, lever_angle_deg: float = 180.0, length: float = 0.12,
                radius: float = 0.01, standoff: float = 0.06, rose: bool = True, box_grip: bool = False,
                axis_at=(0.0, 0.0)):
    """A door plane with one lever. Returns (shapes, T_camera_handle).

    In the door frame (z out of the door), the axis is at ``axis_at`` and the lever
    points at ``lever_angle_deg`` about z (180 = toward the camera's left when
    the door faces it squarely).
    """
    Rz = rot_z(math.radians(lever_angle_deg))
    T_door_handle = make_T(Rz, [axis_at[0], axis_at[1], 0.0])
    T = T_camera_door @ T_door_handle
    R, o = T[:3, :3], T[:3, 3]
    x, z = R[:, 0], R[:, 2]
    shapes = [Plane(z, -float(z @ o))]
    if rose:
        shapes.append(Cylinder(o + z * 0.006, z, 0.0275, 0.006))
    shapes.append(Cylinder(o + z * standoff / 2, z, max(0.008, 0.8 * radius), standoff / 2))
    centre = o + z * standoff + x * (length - radius) / 2
    if box_grip:
        shapes.append(Box(centre, R, np.array([(length + radius) / 2, radius, radius])))
    else:
        shapes.append(Cylinder(centre, x, radius, (length + radius) / 2))
    return shapes, T
