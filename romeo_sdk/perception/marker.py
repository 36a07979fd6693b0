"""The visual hand pose: an ArUco marker on the wrist, seen by the head camera.

Why: ROMEO's cable-driven joints make forward kinematics miss the hand by
centimetres, and 2017 tracked four blobs on the wrist for that reason. A marker
gives the hand's pose in the camera frame directly; OpenCV detects it and
solvePnP (IPPE for squares) gives its pose, refined to sub-pixel corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from romeo_sdk.errors import PerceptionInputError
from romeo_sdk.geometry import inv_T, make_T, rpy_to_R
from romeo_sdk.interfaces.camera import RGBDFrame
from romeo_sdk.profiles.profile import MarkerSpec

BORDER = 0.25  # white margin around the black square, as a share of its side (detection needs a quiet zone)


def aruco_dictionary(name: str):
    import cv2

    key = getattr(cv2.aruco, name, None)
    if key is None:
        raise PerceptionInputError(f"unknown ArUco dictionary '{name}' (e.g. DICT_4X4_50)")
    return cv2.aruco.getPredefinedDictionary(key)


def marker_image(spec: MarkerSpec, pixels: int = 240) -> np.ndarray:
    """The printable marker with its white quiet zone, uint8 RGB."""
    import cv2

    img = cv2.aruco.generateImageMarker(aruco_dictionary(spec.dictionary), spec.id, pixels, borderBits=1)
    m = round(pixels * BORDER)
    img = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=255)
    return cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)


def T_frame_marker(spec: MarkerSpec) -> np.ndarray:
    return make_T(rpy_to_R(spec.rpy), spec.xyz)


@dataclass
class MarkerDetection:
    T_camera_marker: np.ndarray
    corners: np.ndarray  # (4, 2) pixels
    reprojection_px: float


class MarkerDetector:
    def __init__(self, spec: MarkerSpec) -> None:
        import cv2

        self.spec = spec
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._det = cv2.aruco.ArucoDetector(aruco_dictionary(spec.dictionary), params)
        s = spec.size / 2
        # OpenCV's square order: top-left, top-right, bottom-right, bottom-left; x right, y up, z out
        self._obj = np.array([[-s, s, 0], [s, s, 0], [s, -s, 0], [-s, -s, 0]], np.float64)

    def detect(self, frame: RGBDFrame) -> MarkerDetection | None:
        import cv2

        gray = cv2.cvtColor(np.ascontiguousarray(frame.rgb), cv2.COLOR_RGB2GRAY)
        corners, ids, _ = self._det.detectMarkers(gray)
        if ids is None:
            return None
        hits = [c for c, i in zip(corners, ids.ravel(), strict=True) if i == self.spec.id]
        if len(hits) != 1:
            return None
        img = hits[0].reshape(4, 2).astype(np.float64)
        K = frame.intrinsics.K
        # a small square has two IPPE poses that both fit the corners (a tilt flip); keep both,
        # let the depth image's plane choose, and refine the chosen one with it
        n_sol, rvecs, tvecs, _ = cv2.solvePnPGeneric(self._obj, img, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not n_sol:
            return None
        plane = _marker_plane(frame, img)
        best = None
        for rvec, tvec in zip(rvecs, tvecs, strict=True):
            R, _ = cv2.Rodrigues(rvec)
            proj, _ = cv2.projectPoints(self._obj, rvec, tvec, K, None)
            err = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - img) ** 2, axis=1))))
            agree = float(R[:, 2] @ plane[0]) if plane is not None else 0.0
            key = (-agree, err) if plane is not None else (err,)
            if best is None or key < best[0]:
                best = (key, R, tvec.ravel(), err)
        _, R, t, err = best
        if plane is not None:
            R, t = _refine_with_plane(frame, img, R, t, plane)
        return MarkerDetection(make_T(R, t), img, err)


def _marker_plane(frame: RGBDFrame, img: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The plane (normal toward the camera, d) of the depth pixels inside the marker, if flat."""
    import cv2

    from romeo_sdk.perception.depth import ray_grid
    from romeo_sdk.perception.plane import fit_plane

    k = frame.intrinsics
    mask = np.zeros((k.height, k.width), np.uint8)
    inner = img.mean(axis=0) + 0.8 * (img - img.mean(axis=0))  # stay off the edges
    cv2.fillConvexPoly(mask, np.round(inner).astype(np.int32), 1)
    rows, cols = np.nonzero(mask)
    z = frame.depth[rows, cols]
    ok = np.isfinite(z)
    if ok.sum() < 30:
        return None
    X, Y = ray_grid(k)
    zz = z[ok].astype(np.float64)
    P = np.column_stack([X[rows[ok], cols[ok]] * zz, Y[rows[ok], cols[ok]] * zz, zz])
    n, d, rms = fit_plane(P)
    return (n, d) if rms < 0.003 else None


def _refine_with_plane(frame: RGBDFrame, img: np.ndarray, R: np.ndarray, t: np.ndarray,
                       plane: tuple[np.ndarray, float]) -> tuple[np.ndarray, np.ndarray]:
    """Tilt and range from the depth plane, in-plane rotation from the corners.

    PnP on a marker some 40 px wide is weak in depth and tilt (a few mm, a few
    degrees); its ~1000 depth pixels are not. Turn the PnP rotation so its z is
    the plane's normal, and put the centre where the ray through the image
    centre meets the plane.
    """
    from romeo_sdk.geometry import so3_exp

    n, d = plane
    zm = R[:, 2]
    axis = np.cross(zm, n)
    s_, c_ = np.linalg.norm(axis), float(zm @ n)
    if c_ < 0.8:  # still far apart: something else is in the marker's pixels
        return R, t
    if s_ > 1e-12:
        R = so3_exp(axis / s_ * np.arctan2(s_, c_)) @ R
    k = frame.intrinsics
    c = img.mean(axis=0)
    ray = np.array([(c[0] - k.cx) / k.fx, (c[1] - k.cy) / k.fy, 1.0])
    den = float(n @ ray)
    if abs(den) > 1e-6:
        t = ray * (-d / den)
    return R, t


class VisualHandPose:
    """``T_base_hand`` from the wrist marker, for the servo loops.

    The camera is read at ``rate_hz`` of backend time (it renders slowly, and a
    real one runs at 15-30 Hz). Each detection fixes the correction
    ``T_visual @ inv(T_fk)``; between detections the hand pose is forward
    kinematics with that correction, so the loop runs every tick and the
    encoders' bias is removed each time the camera sees the marker. Before the
    first sighting it raises, or with ``fk_until_seen`` it returns plain FK.
    """

    def __init__(self, robot, loop, marker: str | None = None, rate_hz: float = 10.0, resolution: str = "vga",
                 max_reprojection_px: float = 2.0, fk_until_seen: bool = False) -> None:
        # default: the marker on the loop's own hand
        spec = robot.profile.markers[marker or loop.wbc.arm.marker or next(iter(robot.profile.markers))]
        self.robot, self.loop, self.spec = robot, loop, spec
        self.detector = MarkerDetector(spec)
        self.period = 1.0 / rate_hz
        self.max_err = max_reprojection_px
        self.resolution = resolution
        self.fk_until_seen = fk_until_seen
        self.correction: np.ndarray | None = None
        self.last_read = -np.inf
        self.detections = 0
        self.misses = 0
        tip = loop.wbc.arm.tip_frame
        self._T_frame_tip = inv_T(loop.wbc.T_base(spec.frame)) @ loop.wbc.T_base(tip)  # rigid on the hand

    def __call__(self) -> np.ndarray:
        T_fk = self.loop.sync()
        now = self.robot.clock.now()
        if now - self.last_read >= self.period - 1e-9:
            self.last_read = now
            self._look(T_fk)
        if self.correction is None:
            if not self.fk_until_seen:
                raise PerceptionInputError("the wrist marker has not been seen: is the hand in the camera's view?")
            return T_fk  # until the marker is seen, FK steers the hand (toward a goal the head looks at)
        return self.correction @ T_fk

    def _look(self, T_fk: np.ndarray) -> None:
        cam = self.robot.camera
        cam.set_resolution(self.resolution)
        frame = cam.read()
        det = self.detector.detect(frame)
        if det is None or det.reprojection_px > self.max_err:
            self.misses += 1
            return
        T_base_marker = frame.T_base_camera @ det.T_camera_marker
        T_base_hand = T_base_marker @ inv_T(T_frame_marker(self.spec)) @ self._T_frame_tip
        self.correction = T_base_hand @ inv_T(T_fk)
        self.detections += 1
