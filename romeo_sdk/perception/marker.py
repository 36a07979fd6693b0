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
        ok, rvec, tvec = cv2.solvePnP(self._obj, img, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return None
        proj, _ = cv2.projectPoints(self._obj, rvec, tvec, K, None)
        err = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - img) ** 2, axis=1))))
        R, _ = cv2.Rodrigues(rvec)
        t = tvec.ravel()
        # PnP on a 3 cm square is weak in depth (~1% of the range); the depth image at the
        # marker's centre is not: rescale the translation along its ray to match it
        c = np.round(img.mean(axis=0)).astype(int)
        win = frame.depth[max(0, c[1] - 2):c[1] + 3, max(0, c[0] - 2):c[0] + 3]
        if win.size and np.isfinite(win).sum() >= 5 and t[2] > 0:
            z = float(np.nanmedian(win))
            if abs(z - t[2]) < 0.05 * t[2]:
                t = t * (z / t[2])
        return MarkerDetection(make_T(R, t), img, err)


class VisualHandPose:
    """``T_base_hand`` from the wrist marker, for the servo loops.

    The camera is read at ``rate_hz`` of backend time (it renders slowly, and a
    real one runs at 15-30 Hz). Each detection fixes the correction
    ``T_visual @ inv(T_fk)``; between detections the hand pose is forward
    kinematics with that correction, so the loop runs every tick and the
    encoders' bias is removed each time the camera sees the marker.
    """

    def __init__(self, robot, loop, marker: str = "wrist", rate_hz: float = 10.0, resolution: str = "qvga",
                 max_reprojection_px: float = 2.0) -> None:
        spec = robot.profile.markers[marker]
        self.robot, self.loop, self.spec = robot, loop, spec
        self.detector = MarkerDetector(spec)
        self.period = 1.0 / rate_hz
        self.max_err = max_reprojection_px
        self.resolution = resolution
        self.correction: np.ndarray | None = None
        self.last_seen = -np.inf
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
            raise PerceptionInputError("the wrist marker has not been seen: is the hand in the camera's view?")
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
        self.last_seen = self.robot.clock.now()
        self.detections += 1
