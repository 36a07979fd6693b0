"""The 2017 door-handle pipeline (lagadic/door_handle_detection), re-implemented as the baseline.

Faithful to what was published (``../shared/NOTES.md`` section 1), parameters
included: a 5 mm voxel grid over the whole cloud; the largest RANSAC plane
(1 cm, refined, no axis constraint, 100 inliers at least; PCL's in 2017, our
seeded ``ransac_plane`` here) taken as the door,
its normal toward the camera; a slab of raw points 7.5 +- 2 cm in front of it
(50 at least); an orthogonal-regression line through the slab, its sign from a
configured "handle on the right" flag; x = line, z = normal, y = z x x; the
origin moved from the centroid by -length/2 + 1.5 cm with a configured 10 cm
length; a blob tracker on the slab mask (dilate x2, erode x3, dilate x1,
4-connexity), seeded by a click on the handle, whose bounding box, grown by
1/32, bounds the next search; and an
18-state constant-acceleration Kalman filter over position and Euler angles at
dt = 1/12.5 s.

Three adaptations, all to make it comparable, none to make it better:
- the 2017 frame's origin sat in front of the door, on the grip; the estimate
  reports it projected onto its door plane, where ours (and the ground truth)
  put the rotation axis;
- its y axis was not re-orthogonalised; the reported rotation is the nearest
  orthonormal one (the lever lies almost in the door plane, so the change is
  a fraction of a degree);
- the depth->RGB shift (a 2.5 cm translation for the SR300) is not applied:
  the simulated RGB-D is registered.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cv2
import numpy as np

from romeo_sdk.interfaces.camera import RGBDFrame
from romeo_sdk.perception.depth import check_frame, ray_grid
from romeo_sdk.perception.estimate import DoorPlane, HandleEstimate, Status, Track
from romeo_sdk.perception.plane import fit_plane, ransac_plane


@dataclass
class SeedConfig:
    voxel: float = 0.005
    plane_threshold: float = 0.01
    plane_iterations: int = 1000
    min_plane_inliers: int = 100
    height_dh: float = 0.075  # launch file: slab centre in front of the plane
    slab_half: float = 0.02
    min_slab_points: int = 50
    handle_length: float = 0.10  # configured, not measured
    handle_on_right: bool = True  # configured per door: the lever points left in the image
    kalman_dt: float = 1 / 12.5
    seed: int = 0


class SeedLocalizer:
    method = "seed"

    def __init__(self, config: SeedConfig | None = None) -> None:
        self.config = config or SeedConfig()
        self.reset()

    def reset(self, click: tuple[float, float] | None = None) -> None:
        """Forget the track. ``click`` (u, v) seeds the blob tracker, as the 2017 operator's mouse
        click on the handle did; without it the projected slab centroid seeds it."""
        self._click = click
        self._roi: tuple[int, int, int, int] | None = None
        self._blob_seed: tuple[float, float] | None = None
        self._kf = _EulerKalman(self.config.kalman_dt)

    def localize(self, frame: RGBDFrame) -> HandleEstimate:
        import open3d as o3d

        t0 = time.perf_counter()
        cfg = self.config
        depth = check_frame(frame)
        k = frame.intrinsics
        base = dict(stamp=frame.stamp, frame_id=frame.frame_id, elapsed_s=0.0)

        def done(**kw) -> HandleEstimate:
            kw.setdefault("track", Track.NEW)
            return HandleEstimate(**{**base, **kw, "elapsed_s": time.perf_counter() - t0})

        X, Y = ray_grid(k)
        valid = np.isfinite(depth)
        cloud = np.stack([X * depth, Y * depth, depth], axis=-1)  # organised raw cloud
        pts = cloud[valid].astype(np.float64)
        if len(pts) < cfg.min_plane_inliers:
            return done(status=Status.NO_DOOR, reason="no plane (empty cloud)")
        cloud_o3d = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        voxels = np.asarray(cloud_o3d.voxel_down_sample(cfg.voxel).points)
        found = ransac_plane(voxels, cfg.plane_threshold, cfg.plane_iterations, np.random.default_rng(cfg.seed))
        if found is None:
            return done(status=Status.NO_DOOR, reason="no plane (too few points)")
        inliers = found[2]
        count = int(np.count_nonzero(inliers))
        if count < cfg.min_plane_inliers:
            return done(status=Status.NO_DOOR, reason=f"no plane ({count} inliers < {cfg.min_plane_inliers})")
        n, d, rms = fit_plane(voxels[inliers])  # refined, toward the camera
        plane = DoorPlane(n, d, count, rms)
        base["door_plane"] = plane
        # slab of raw points, inside the blob tracker's search region
        h = cloud @ n.astype(np.float32) + np.float32(d)
        with np.errstate(invalid="ignore"):
            slab = valid & (np.abs(h - cfg.height_dh) <= cfg.slab_half)
        if self._roi is not None:
            u0, v0, u1, v1 = self._roi
            region = np.zeros_like(slab)
            region[v0:v1, u0:u1] = True
            slab &= region
        rows, cols = np.nonzero(slab)
        if len(rows) < cfg.min_slab_points:
            self._roi = None
            return done(status=Status.NO_HANDLE, reason=f"{len(rows)} slab points < {cfg.min_slab_points}")
        P = cloud[rows, cols].astype(np.float64)
        c = P.mean(axis=0)
        _, _, vt = np.linalg.svd(P - c, full_matrices=False)
        x = vt[0]
        if (x[0] > 0) == cfg.handle_on_right:  # handle on the right: its lever points left
            x = -x
        y = np.cross(n, x)
        origin = c + x * (-cfg.handle_length / 2 + 0.015)
        self._track_blob(slab, k, origin)
        # Kalman over position and Euler angles, as published
        R = np.column_stack([x, y, n])
        u, _, wt = np.linalg.svd(R)
        R = u @ wt
        pos, R = self._kf.step(origin, R)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = pos - (n @ pos + d) * n
        return done(status=Status.OK, T_camera_handle=T, length=cfg.handle_length,
                    standoff=float(n @ c + d), hinge_side="left" if cfg.handle_on_right else "right",
                    confidence=1.0, track=Track.TRACKING if self._kf.steps > 1 else Track.NEW,
                    candidates=1, roi=self._roi, grip_pixels=np.column_stack([cols, rows]))

    def _track_blob(self, slab: np.ndarray, k, origin: np.ndarray) -> None:
        cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
        m = slab.astype(np.uint8)
        m = cv2.dilate(m, cross, iterations=2)
        m = cv2.erode(m, cross, iterations=3)
        m = cv2.dilate(m, cross, iterations=1)
        count, labels, stats, cents = cv2.connectedComponentsWithStats(m, connectivity=4)
        if count <= 1:
            self._roi = None
            return
        if self._blob_seed is None and self._click is not None:
            su, sv = self._click
        elif self._blob_seed is None:
            su, sv = k.fx * origin[0] / origin[2] + k.cx, k.fy * origin[1] / origin[2] + k.cy
        else:
            su, sv = self._blob_seed
        iu, iv = round(float(su)), round(float(sv))
        if 0 <= iv < labels.shape[0] and 0 <= iu < labels.shape[1] and labels[iv, iu] > 0:
            best = int(labels[iv, iu])
        else:
            dist = np.hypot(cents[1:, 0] - su, cents[1:, 1] - sv)
            best = 1 + int(np.argmin(dist))
        x0, y0, w, h, _ = stats[best]
        gx, gy = w / 32, h / 32
        self._roi = (max(0, int(x0 - gx)), max(0, int(y0 - gy)),
                     min(k.width, math.ceil(x0 + w + gx)), min(k.height, math.ceil(y0 + h + gy)))
        self._blob_seed = (float(cents[best, 0]), float(cents[best, 1]))


class _EulerKalman:
    """Constant acceleration over [x y z roll pitch yaw]: 18 states, as in 2017."""

    def __init__(self, dt: float) -> None:
        self.steps = 0
        F1 = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
        self.F = np.kron(np.eye(6), F1)  # state order: (p, v, a) per coordinate
        self.H = np.kron(np.eye(6), np.array([[1.0, 0.0, 0.0]]))
        self.Q = np.kron(np.eye(6), np.diag([1e-6, 1e-5, 1e-4]))
        self.R = np.eye(6) * 4e-5
        self.x = np.zeros(18)
        self.P = np.eye(18)

    def step(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.concatenate([p, _euler(R)])
        if self.steps == 0:
            self.x[:] = 0
            self.x[0::3] = z
        else:
            self.x = self.F @ self.x
            self.P = self.F @ self.P @ self.F.T + self.Q
            S = self.H @ self.P @ self.H.T + self.R
            K = self.P @ self.H.T @ np.linalg.inv(S)
            self.x = self.x + K @ (z - self.H @ self.x)  # Euler angles differenced raw: wraps badly
            self.P = (np.eye(18) - K @ self.H) @ self.P
        self.steps += 1
        out = self.x[0::3]
        return out[:3].copy(), _from_euler(out[3:])


def _euler(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw with R = Rz Ry Rx."""
    return np.array([math.atan2(R[2, 1], R[2, 2]), -math.asin(max(-1.0, min(1.0, R[2, 0]))),
                     math.atan2(R[1, 0], R[0, 0])])


def _from_euler(e: np.ndarray) -> np.ndarray:
    from romeo_sdk.geometry import rpy_to_R

    return rpy_to_R(e)
