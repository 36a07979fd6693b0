"""HandleLocalizer: the door plane and a 6D handle frame from one RGB-D frame, tracked over time.

Pipeline (all on the organised depth image, see ``depth.py``):

1. Door plane: from the last frame's plane when tracking (inliers, least
   squares), else seeded RANSAC on a strided sample, skipping planes whose
   normal is not horizontal in the robot base frame (floor, ceiling). A plane
   seen almost edge-on is refused.
2. What protrudes 2-12 cm in front of the plane, on a strided height map
   (detection) or at full resolution in a region of interest around the
   tracked handle; connected components in the image.
3. Each component is tested as a lever (``lever.py``): extent, width,
   elongation, lever length 4-20 cm, and the door behind it. Zero candidates
   is ``no_handle``; two or more without a track to choose by is ``ambiguous``.
4. While tracking, only pixels at the tracked grip's stand-off, within a lever
   length of the tracked axis, are used; among them, the lever is the dominant
   direction around the axis, so a hand beside or on the handle is voted out.
   When the hand hides the axis end (the lever looks shorter), the tracked axis
   point is kept and only the direction is measured.
5. The answer is filtered on SE(3) in the robot base frame (``se3_filter.py``),
   so a moving head does not look like a moving handle.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from romeo_sdk.geometry import inv_T
from romeo_sdk.interfaces.camera import RGBDFrame
from romeo_sdk.perception import plane as planes
from romeo_sdk.perception.depth import check_frame, project, ray_grid
from romeo_sdk.perception.estimate import DoorPlane, HandleEstimate, Status, Track
from romeo_sdk.perception.lever import LeverFit, LeverLimits, fit_lever, heights
from romeo_sdk.perception.se3_filter import SE3Filter, SE3FilterConfig


@dataclass
class LocalizerConfig:
    # m in front of the door plane: a grip from 2 cm (a finger's room) to 12 cm off the door
    protrusion_min: float = 0.02
    protrusion_max: float = 0.12
    plane_threshold: float = 0.01  # m, RANSAC and refit inlier distance
    ransac_iterations: int = 200
    plane_points: int = 4800  # about this many points for RANSAC (stride chosen to match)
    min_plane_fraction: float = 0.08  # of the sampled valid points
    max_door_tilt_deg: float = 25.0  # door normal vs horizontal in the base frame
    max_view_angle_deg: float = 75.0  # beyond this the door is seen edge-on
    detect_width: int = 320  # the height map for detection is strided to about this width
    cut_jump: float = 0.015  # m; protruding neighbours further apart than this are different objects
    min_support: float = 0.5  # share of a candidate's surroundings that must be door
    track_band: float = 0.02  # m, beyond the grip radius, of stand-off while tracking
    occluded_length: float = 0.85  # a tracked lever shorter than this share is taken as occluded
    track_turn: float = math.radians(25)  # rad, how far the lever may turn between two frames
    axis_step: float = 0.006  # m; a tracked axis point moving further in one frame is not trusted
    roi_pixels: int = 30000  # a tracking window larger than this is strided down to it
    seed: int = 0  # RANSAC seed: the same frames give the same answers
    limits: LeverLimits = field(default_factory=LeverLimits)
    filter: SE3FilterConfig = field(default_factory=SE3FilterConfig)


@dataclass
class _Track:
    """What is remembered between frames, in the robot base frame (static while the head moves)."""

    T_base_handle: np.ndarray
    n_base: np.ndarray
    p_base: np.ndarray  # a point of the door plane
    length: float
    standoff: float
    radius: float
    hinge_side: str
    plane_inliers: int


class HandleLocalizer:
    """``localize(frame)`` once per frame; call ``reset()`` when the scene changes."""

    method = "ours"

    def __init__(self, config: LocalizerConfig | None = None) -> None:
        self.config = config or LocalizerConfig()
        self.filter = SE3Filter(self.config.filter)
        self._track: _Track | None = None

    def reset(self) -> None:
        self.filter.reset()
        self._track = None

    # ------------------------------------------------------------------ entry
    def localize(self, frame: RGBDFrame) -> HandleEstimate:
        t0 = time.perf_counter()
        depth = check_frame(frame)
        k = frame.intrinsics
        T_base_cam = np.asarray(frame.T_base_camera, dtype=np.float64)
        if T_base_cam.shape != (4, 4) or not np.all(np.isfinite(T_base_cam)):
            T_base_cam = None
        up = T_base_cam[2, :3] if T_base_cam is not None else None  # base z in the camera frame
        prior = self._track if (self._track is not None and T_base_cam is not None) else None
        est = self._localize(frame, depth, k, T_base_cam, up, prior)
        return _with_time(est, time.perf_counter() - t0)

    # --------------------------------------------------------------- stages
    def _localize(self, frame, depth, k, T_base_cam, up, prior) -> HandleEstimate:
        cfg = self.config
        base = dict(stamp=frame.stamp, frame_id=frame.frame_id, elapsed_s=0.0)
        stride = max(1, round(math.sqrt(k.width * k.height / cfg.plane_points)))
        pts = planes.sample_points(depth, k, stride)
        if len(pts) < 50:
            return self._fail(Status.NO_DOOR, "no valid depth in the image", base)
        plane = None
        T_cam_base = inv_T(T_base_cam) if T_base_cam is not None else None
        if prior is not None:
            n = T_cam_base[:3, :3] @ prior.n_base
            d = -float(n @ (T_cam_base[:3, :3] @ prior.p_base + T_cam_base[:3, 3]))
            cand = planes.refine(pts, n, d, 1.5 * cfg.plane_threshold)
            if cand is not None and cand.inliers >= 0.3 * prior.plane_inliers and \
                    math.degrees(math.acos(min(1.0, abs(float(cand.normal @ n))))) < 10:
                plane = planes.refine(pts, cand.normal, cand.d, cfg.plane_threshold)
        if plane is None:
            plane, why = self._find_plane(pts, up)
            if plane is None:
                return self._fail(Status.NO_DOOR, why, base)
        view = planes.viewing_angle_deg(plane, pts)
        if view > cfg.max_view_angle_deg:
            return self._fail(Status.NO_DOOR, f"door seen edge-on ({view:.0f} deg from its normal)", base)
        base["door_plane"] = plane
        if prior is not None:
            est = self._track_step(frame, depth, k, plane, T_base_cam, T_cam_base, prior, base)
            if est is not None:
                return est
        return self._detect(frame, depth, k, plane, T_base_cam, base)

    def _find_plane(self, pts: np.ndarray, up) -> tuple[DoorPlane | None, str]:
        cfg = self.config
        need = max(50, int(cfg.min_plane_fraction * len(pts)))
        tilted = 0
        for n, d, count in planes.ransac_planes(pts, cfg.plane_threshold, cfg.ransac_iterations, cfg.seed):
            if count < need:
                break
            if not planes.is_vertical(n, up, cfg.max_door_tilt_deg):
                tilted += 1
                continue
            plane = planes.refine(pts, n, d, cfg.plane_threshold)
            if plane is not None and plane.inliers >= need:
                return plane, ""
        extra = f" ({tilted} floor-like plane(s) skipped)" if tilted else ""
        return None, f"no vertical plane with {need}+ supporting points{extra}"

    def _detect(self, frame, depth, k, plane, T_base_cam, base) -> HandleEstimate:
        cfg = self.config
        step = max(1, round(k.width / cfg.detect_width))
        Hs = heights(depth, k, plane, slice(None), slice(None), step)
        with np.errstate(invalid="ignore"):
            mask = (Hs >= cfg.protrusion_min) & (Hs <= cfg.protrusion_max)
        mask = _cut_depth_jumps(mask, Hs, cfg.cut_jump).astype(np.uint8)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        fits: list[tuple[LeverFit, tuple, np.ndarray]] = []
        rejected: list[str] = []
        for i in range(1, count):
            x0, y0, w, h, area = stats[i]
            if area < 3:
                rejected.append("speck")
                continue
            roi = (x0 * step, y0 * step, min(k.width, (x0 + w) * step + step),
                   min(k.height, (y0 + h) * step + step))
            comp = labels[y0:y0 + h, x0:x0 + w] == i
            res = self._fit_in_roi(depth, k, plane, roi, comp, step, (x0, y0))
            if isinstance(res, str):
                rejected.append(res)
            else:
                fits.append(res)
        base["candidates"] = len(fits)
        if not fits:
            why = "nothing protrudes 2-12 cm from the door" if count <= 1 else \
                f"{count - 1} object(s) in front of the door, none handle-shaped ({_tally(rejected)})"
            return self._fail(Status.NO_HANDLE, why, base)
        if len(fits) > 1:
            where = ", ".join(f"[{f[0].origin[0]:+.2f} {f[0].origin[1]:+.2f} {f[0].origin[2]:.2f}]" for f in fits)
            return self._fail(Status.AMBIGUOUS, f"{len(fits)} handle-shaped candidates at {where} m", base)
        fit, roi, pix = fits[0]
        self.filter.reset()
        return self._report(fit, plane, roi, pix, T_base_cam, base, fresh=True)

    def _fit_in_roi(self, depth, k, plane, roi, comp, step, comp_origin, axis_hint=None, gate=None):
        """Full-resolution points of a component, its surroundings, and the lever fit."""
        cfg = self.config
        u0, v0, u1, v1 = roi
        pad = 12
        U0, V0 = max(0, u0 - pad), max(0, v0 - pad)
        U1, V1 = min(k.width, u1 + pad), min(k.height, v1 + pad)
        # big windows (a handle close up) are strided: the fit needs hundreds of points, not 1e5
        st = 1 if comp is not None else max(1, math.ceil(math.sqrt((U1 - U0) * (V1 - V0) / cfg.roi_pixels)))
        X, Y = ray_grid(k)
        zw = depth[V0:V1:st, U0:U1:st]
        Pw = np.stack([X[V0:V1:st, U0:U1:st] * zw, Y[V0:V1:st, U0:U1:st] * zw, zw], axis=-1)  # window points
        n32 = plane.normal.astype(np.float32)
        Hf = Pw @ n32 + np.float32(plane.d)
        with np.errstate(invalid="ignore"):
            inside = (Hf >= cfg.protrusion_min) & (Hf <= cfg.protrusion_max)
        if comp is not None:
            # keep the full-resolution pixels near the strided component
            big = np.zeros_like(inside)
            cu, cv_ = comp_origin
            rr, cc = np.nonzero(comp)
            rr = (rr + cv_) * step - V0
            cc = (cc + cu) * step - U0
            okk = (rr >= 0) & (rr < big.shape[0]) & (cc >= 0) & (cc < big.shape[1])
            big[rr[okk], cc[okk]] = True
            big = cv2.dilate(big.astype(np.uint8), np.ones((2 * step + 1, 2 * step + 1), np.uint8)) > 0
            inside &= big
        if gate is not None:
            inside &= gate(Pw, Hf)
        rows, cols = np.nonzero(inside)
        if len(rows) < max(8, cfg.limits.min_points // (st * st)):
            return f"too few points ({len(rows)})"
        P = Pw[rows, cols].astype(np.float64)
        H = plane.height(P)
        rows, cols = rows * st + V0, cols * st + U0
        if gate is None and (rows.min() <= 1 or cols.min() <= 1 or rows.max() >= k.height - 2 or
                             cols.max() >= k.width - 2):
            return "cut by the image border"  # its ends are not seen: no length, no axis end
        # the door behind: the ring around the candidate should be door plane (or a rose)
        ring = cv2.dilate(inside.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
        ring &= ~(cv2.dilate(inside.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
        hr = Hf[ring]
        hr = hr[np.isfinite(hr)]
        if gate is None and len(hr) >= 10:
            support = float(np.mean((hr > -cfg.plane_threshold) & (hr < cfg.protrusion_min)))
            if support < cfg.min_support:
                return f"not in front of the door (support {support:.2f})"
        # low structure (rose, shaft) for telling the axis end
        grip_floor = float(np.percentile(H, 10)) - 0.004
        low_thr = max(0.004, 3 * plane.rms)
        with np.errstate(invalid="ignore"):
            lowm = (Hf > low_thr) & (Hf < min(grip_floor, cfg.protrusion_min + 0.01))
        low = Pw[lowm].astype(np.float64)
        res = fit_lever(P, H, plane, k, low, cfg.limits, axis_hint=axis_hint, pixel_step=st)
        if isinstance(res, str):
            return res
        return res, (U0, V0, U1, V1), np.column_stack([cols, rows])

    def _track_step(self, frame, depth, k, plane, T_base_cam, T_cam_base, prior: _Track, base):
        """Measure the tracked handle inside its region of interest; None = fall back to detection."""
        cfg = self.config
        T_pred = T_cam_base @ prior.T_base_handle
        a = T_pred[:3, 3]
        # the predicted axis, re-seated on this frame's door plane
        a = a - plane.height(a[None])[0] * plane.normal
        reach = prior.length + 0.04
        e1 = T_pred[:3, 0] - plane.normal * (T_pred[:3, 0] @ plane.normal)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(plane.normal, e1)
        corners = np.array([a + sx * reach * e1 + sy * reach * e2 + hz * plane.normal
                            for sx in (-1, 1) for sy in (-1, 1) for hz in (0.0, cfg.protrusion_max)])
        if np.any(corners[:, 2] <= 0.05):
            return None
        uv = project(corners, k)
        u0, v0 = np.floor(uv.min(axis=0)).astype(int)
        u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + 1
        u0, v0, u1, v1 = max(0, u0), max(0, v0), min(k.width, u1), min(k.height, v1)
        if u1 - u0 < 4 or v1 - v0 < 4:
            return self._coast(prior, T_cam_base, plane, base, "tracked handle left the image")
        band = prior.radius + cfg.track_band
        near_axis = [0]  # pixels of something in front of the grip, near the tracked axis

        def gate(Pw, Hf):
            with np.errstate(invalid="ignore"):
                ok = np.abs(Hf - prior.standoff) <= band
                front = (Hf > prior.standoff + band) & (Hf < 1.0)
            if front.any():
                fq = Pw[front] - a.astype(np.float32)
                fr = np.hypot(fq @ e1.astype(np.float32), fq @ e2.astype(np.float32))
                near_axis[0] = int(np.sum(fr < prior.radius + 0.03))
            rows, cols = np.nonzero(ok)
            dq = Pw[rows, cols] - a.astype(np.float32)  # in-plane offsets from the tracked axis
            c1, c2 = dq @ e1.astype(np.float32), dq @ e2.astype(np.float32)
            rad = np.hypot(c1, c2)
            keep = rad <= prior.length + 0.03
            # vote for the lever direction about the tracked axis; a hand is off that line
            # (the tracked direction is angle 0; a lever turns a few degrees per frame at most,
            # so only directions near it may win, and a palm beside the grip cannot)
            ang = np.arctan2(c2, c1)
            far = keep & (rad > 0.03) & (np.abs(ang) < cfg.track_turn)
            if far.sum() >= 10:
                hist, edges = np.histogram(ang[far], bins=36, range=(-cfg.track_turn, cfg.track_turn),
                                           weights=1.0 / np.maximum(rad[far], 0.03))
                smooth = hist + np.roll(hist, 1) + np.roll(hist, -1)
                mode = edges[int(np.argmax(smooth))] + cfg.track_turn / 36
                dang = np.abs(ang - mode)
                perp = np.abs(rad * np.sin(dang))
                keep &= (rad <= 0.03) | ((dang < math.radians(30)) & (perp < prior.radius + 0.012))
            else:
                keep &= rad <= 0.03
            out = np.zeros_like(ok)
            out[rows[keep], cols[keep]] = True
            return out

        res = self._fit_in_roi(depth, k, plane, (u0, v0, u1, v1), None, 1, (0, 0), axis_hint=a, gate=gate)
        if isinstance(res, str):
            hidden = self._occluded_share(depth, k, a, e1, plane.normal, prior)
            if hidden >= 0.5:
                return self._coast(prior, T_cam_base, plane, base,
                                   f"handle {100 * hidden:.0f}% hidden by something in front of it", occluded=True)
            return self._coast(prior, T_cam_base, plane, base, f"tracked handle not measured: {res}")
        fit, roi, pix = res
        # a hand over the axis end, a lever that looks shorter, or an axis that jumped: the
        # measured axis point is not the handle's; keep the tracked one
        occluded = near_axis[0] >= 5 or self._axis_end_hidden(depth, k, a, e1, plane.normal, prior) or \
            fit.length < cfg.occluded_length * prior.length or np.linalg.norm(fit.origin - a) > cfg.axis_step
        if occluded:
            # keep the tracked axis point and length; measure only the lever direction
            tip = fit.origin + fit.x * fit.length
            x = tip - a
            x -= plane.normal * (x @ plane.normal)
            if np.linalg.norm(x) < 0.03:
                return self._coast(prior, T_cam_base, plane, base, "handle hidden (only its axis end is seen)")
            weight = float(np.clip(np.linalg.norm(x) / prior.length, 0.1, 1.0)) ** 2
            fit = LeverFit(a, x / np.linalg.norm(x), prior.length, prior.standoff, prior.radius,
                           fit.end_score, fit.points, fit.extent, fit.width)
        else:
            # a lever's length does not change: only small corrections are let in, slowly
            dl = fit.length - prior.length
            fit.length = prior.length + (0.2 * dl if abs(dl) < 0.01 else 0.0)
        base["candidates"] = 1
        est = self._report(fit, plane, roi, pix, T_base_cam, base, fresh=False, weight=weight if occluded else 1.0,
                           note="lever partly hidden: kept the tracked axis point" if occluded else "")
        return est

    @staticmethod
    def _axis_end_hidden(depth, k, a, x, n, prior: _Track) -> bool:
        """Whether something nearer the camera covers the tracked axis end (hub, rose, cap)."""
        y = np.cross(n, x)
        r, top = prior.radius, prior.standoff + prior.radius
        # the front of the grip around the axis: nothing of the handle can be nearer the camera
        pts = np.array([a + n * top + x * dx + y * dy for dx in (-0.5 * r, 0.0, r, 2.5 * r)
                        for dy in (-0.5 * r, 0.0, 0.5 * r)])
        if np.any(pts[:, 2] <= 0.05):
            return False
        uv = np.round(project(pts, k)).astype(int)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] >= 0) & (uv[:, 1] < k.height)
        z = depth[uv[inside, 1], uv[inside, 0]]
        with np.errstate(invalid="ignore"):
            return bool(np.any(z < pts[inside, 2] - 0.015))

    @staticmethod
    def _occluded_share(depth, k, a, x, n, prior: _Track) -> float:
        """Share of the tracked grip that lies behind something nearer the camera."""
        s = np.linspace(0.1, 1.0, 10) * prior.length
        pts = a + np.outer(s, x) + n * (prior.standoff + prior.radius)
        if np.any(pts[:, 2] <= 0.05):
            return 0.0
        uv = np.round(project(pts, k)).astype(int)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] >= 0) & (uv[:, 1] < k.height)
        if not inside.any():
            return 0.0
        z = depth[uv[inside, 1], uv[inside, 0]]
        with np.errstate(invalid="ignore"):
            front = z < pts[inside, 2] - 0.015
        return float(front.sum()) / len(s)

    # ------------------------------------------------------------ answers
    def _report(self, fit: LeverFit, plane: DoorPlane, roi, pix, T_base_cam, base, fresh: bool,
                note: str = "", weight: float = 1.0) -> HandleEstimate:
        z = plane.normal
        x = fit.x - z * (fit.x @ z)
        x /= np.linalg.norm(x)
        T_cam_h = np.eye(4)
        T_cam_h[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T_cam_h[:3, 3] = fit.origin
        hinge = "right" if x[0] > 0 else "left"  # the lever points toward the hinge
        conf = _confidence(fit, self.config.limits) * (0.5 + 0.5 * weight)
        track = Track.NEW
        if T_base_cam is not None:
            T_base_h = T_base_cam @ T_cam_h
            ok, dp, dr = self.filter.gate(T_base_h)
            if not ok and not fresh:
                prior = self._track
                return self._coast(prior, inv_T(T_base_cam), plane, base,
                                   f"measurement rejected: {100 * dp:.1f} cm / {math.degrees(dr):.0f} deg "
                                   "from the track")
            track = self.filter.update(T_base_h, base["stamp"], weight)
            T_base_f = self.filter.T
            T_cam_h = inv_T(T_base_cam) @ T_base_f
            self._track = _Track(T_base_f, T_base_cam[:3, :3] @ z,
                                 T_base_cam[:3, :3] @ fit.origin + T_base_cam[:3, 3], fit.length,
                                 fit.standoff, fit.radius, hinge, plane.inliers)
        return HandleEstimate(status=Status.OK, T_camera_handle=T_cam_h, length=fit.length,
                              standoff=fit.standoff, grip_radius=fit.radius, hinge_side=hinge,
                              confidence=conf, track=track, reason=note, roi=roi, grip_pixels=pix, **base)

    def _coast(self, prior: _Track | None, T_cam_base, plane, base, why: str, occluded: bool = False
               ) -> HandleEstimate:
        track = self.filter.miss(base["stamp"], occluded=occluded)
        if track is Track.LOST or prior is None:
            self._track = None
            return self._fail(Status.NO_HANDLE, f"{why}; track lost", base, track=Track.LOST)
        T_cam_h = T_cam_base @ prior.T_base_handle
        return HandleEstimate(status=Status.OK, T_camera_handle=T_cam_h, length=prior.length,
                              standoff=prior.standoff, grip_radius=prior.radius, hinge_side=prior.hinge_side,
                              confidence=0.3, track=track, reason=f"{why}; reporting the track", **base)

    def _fail(self, status: Status, why: str, base, track: Track = Track.NEW) -> HandleEstimate:
        if self._track is not None and status is not Status.NO_HANDLE:
            self.filter.miss(base["stamp"])
        return HandleEstimate(status=status, reason=why, track=track, **base)


def _cut_depth_jumps(mask: np.ndarray, H: np.ndarray, jump: float) -> np.ndarray:
    """Drop mask pixels that border another mask pixel across a height jump.

    A hand in front of a lever touches it in the image but not in depth: cutting
    along such jumps keeps them apart. Pixels bordering the door are left alone
    (the door is not in the mask), so a thin grip is not eroded away.
    """
    Hn = np.where(mask, H, np.nan)
    cut = np.zeros_like(mask)
    with np.errstate(invalid="ignore"):
        for dv, du in ((0, 1), (1, 0)):
            a = Hn[: Hn.shape[0] - dv, : Hn.shape[1] - du]
            b = Hn[dv:, du:]
            j = np.abs(a - b) > jump  # False where either is outside the mask (NaN)
            cut[: Hn.shape[0] - dv, : Hn.shape[1] - du] |= j
            cut[dv:, du:] |= j
    return mask & ~cut


def _confidence(fit: LeverFit, lim: LeverLimits) -> float:
    """In [0, 1]: enough points, a plausible length, a decided axis end."""
    c_pts = min(1.0, fit.points / 80.0)
    mid = (lim.length_min + lim.length_max) / 2
    half = (lim.length_max - lim.length_min) / 2
    c_len = max(0.0, 1.0 - max(0.0, abs(fit.length - mid) - half) / 0.02)
    c_end = 0.5 + 0.5 * min(1.0, fit.end_score / 0.3)
    return float(np.clip(c_pts * c_len * c_end, 0.0, 1.0))


def _tally(reasons: list[str]) -> str:
    """'3 too long, 1 too wide' from the per-candidate reasons (numbers dropped)."""
    keys: dict[str, int] = {}
    for r in reasons:
        key = re.sub(r"[-+\d.:]+", "", r.split(" (")[0]).split("cm")[0].strip()
        keys[key] = keys.get(key, 0) + 1
    return ", ".join(f"{v} {k}" for k, v in sorted(keys.items(), key=lambda kv: -kv[1]))


def _with_time(est: HandleEstimate, elapsed: float) -> HandleEstimate:
    return replace(est, elapsed_s=elapsed)


__all__ = ["HandleLocalizer", "LocalizerConfig"]
