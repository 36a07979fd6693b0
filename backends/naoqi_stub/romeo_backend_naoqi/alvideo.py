"""ALVideoDevice: camera subscriptions and ``getImageRemote``'s 12-element answer, the image a raw buffer.

Handles follow NAOqi's rules: a name subscribed again gets ``name_1`` ...
``name_5``, and a 7th subscription under one name is refused; a handle used
after ``unsubscribe`` is an error. Images are rendered by the world when asked
for, at most once per motion cycle for each camera, size and colour space.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
import qi

from romeo_sdk.errors import CommandError
from romeo_sdk.parts.camera import intrinsics_for
from romeo_sdk.profiles.profile import RobotProfile

from .motion import MotionLayer, _number
from .naoqi_api import (
    COLOR_SPACES,
    IMAGE_SIGNATURE,
    K_BGR,
    K_DISTANCE,
    K_RGB,
    K_XYZ,
    MAX_SUBSCRIBERS_PER_NAME,
    encode_depth_mm,
    resolution_size,
)


@dataclass(frozen=True)
class _Subscription:
    camera: int
    resolution: int
    colorspace: int
    fps: int


@qi.multiThreaded()
class ALVideoDevice:
    def __init__(self, motion: MotionLayer, profile: RobotProfile) -> None:
        self._m = motion
        self._profile = profile
        self._cameras = profile.naoqi.cameras
        self._subs: dict[str, _Subscription] = {}
        self._lock = threading.Lock()
        self._frame: dict[tuple[str, int, int], tuple[float, np.ndarray, np.ndarray]] = {}
        self._cache: dict[tuple[str, int, int, int], tuple[float, bytes]] = {}

    def subscribeCamera(self, name, cameraIndex, resolution, colorSpace, fps) -> str:
        if not isinstance(name, str) or not name:
            raise CommandError(f"subscribeCamera: a subscriber name is a non-empty string, got {name!r}")
        cam = int(_number(cameraIndex, "cameraIndex"))
        if cam not in self._cameras:
            raise CommandError(f"subscribeCamera: no camera {cam}; this robot has {sorted(self._cameras)}")
        res = int(_number(resolution, "resolution"))
        resolution_size(res)
        cs = int(_number(colorSpace, "colorSpace"))
        if cs not in COLOR_SPACES:
            names = ", ".join(f"{v[0]} {k}" for k, v in COLOR_SPACES.items())
            raise CommandError(f"subscribeCamera: colour space {cs} not served; the stub serves {names}")
        rate = int(_number(fps, "fps"))
        if not 1 <= rate <= 60:
            raise CommandError(f"subscribeCamera: fps must be 1-60, got {rate}")
        with self._lock:
            for k in range(MAX_SUBSCRIBERS_PER_NAME):
                handle = name if k == 0 else f"{name}_{k}"
                if handle not in self._subs:
                    self._subs[handle] = _Subscription(cam, res, cs, rate)
                    return handle
        raise CommandError(f"subscribeCamera: '{name}' already has {MAX_SUBSCRIBERS_PER_NAME} subscriptions "
                           "(NAOqi's limit); unsubscribe one first")

    def unsubscribe(self, nameId) -> bool:
        with self._lock:
            if nameId not in self._subs:
                raise CommandError(f"unsubscribe: no subscription '{nameId}'")
            del self._subs[nameId]
        return True

    def getSubscribers(self) -> list:
        with self._lock:
            return sorted(self._subs)

    def _sub(self, nameId) -> _Subscription:
        with self._lock:
            sub = self._subs.get(nameId)
        if sub is None:
            raise CommandError(f"no subscription '{nameId}' (unsubscribed, or never subscribed); "
                               "subscribeCamera gives the handle to use")
        return sub

    def getResolution(self, nameId) -> int:
        return self._sub(nameId).resolution

    def getColorSpace(self, nameId) -> int:
        return self._sub(nameId).colorspace

    def getFrameRate(self, nameId) -> int:
        return self._sub(nameId).fps

    def releaseImage(self, nameId) -> bool:
        self._sub(nameId)
        return True

    @qi.bind(IMAGE_SIGNATURE, ("s",))
    def getImageRemote(self, nameId) -> list:
        sub = self._sub(nameId)
        w, h = resolution_size(sub.resolution)
        spec = self._profile.cameras[self._cameras[sub.camera]]
        with self._m.world_access():  # one render serves every colour space of this size and instant
            stamp = self._m.time
            key = (spec.name, w, h)
            if self._frame.get(key, (None,))[0] != stamp:
                self._frame[key] = (stamp, *self._m.world.image(spec.name, w, h))
            _, rgb, depth = self._frame[key]
        ekey = (spec.name, w, h, sub.colorspace)
        cached = self._cache.get(ekey)
        if cached is None or cached[0] != stamp:  # encoded outside the world's lock
            cached = self._cache[ekey] = (stamp, self._encode(spec, rgb, depth, sub.colorspace))
        sec = int(stamp)
        hx, vy = math.radians(spec.hfov_deg) / 2, math.radians(spec.vfov_deg) / 2
        layers = COLOR_SPACES[sub.colorspace][1]
        return [w, h, layers, sub.colorspace, sec, round((stamp - sec) * 1e6), cached[1], sub.camera,
                hx, vy, -hx, -vy]

    def _encode(self, spec, rgb: np.ndarray, depth: np.ndarray, colorspace: int) -> bytes:
        if colorspace == K_RGB:
            return np.ascontiguousarray(rgb).tobytes()
        if colorspace == K_BGR:
            return np.ascontiguousarray(rgb[..., ::-1]).tobytes()
        h, w = depth.shape
        k = intrinsics_for(spec, next(iter(spec.resolutions))).scaled(w, h)
        d = np.where((depth >= k.min_range) & (depth <= k.max_range), depth, np.nan)
        if colorspace in (K_DISTANCE, K_XYZ):
            v, u = np.mgrid[0:h, 0:w]
            x, y = (u - k.cx) / k.fx * d, (v - k.cy) / k.fy * d
            if colorspace == K_XYZ:  # NAOqi's camera frame: x forward, y left, z up
                return np.nan_to_num(np.stack([d, -x, -y], axis=-1)).astype("<f4").tobytes()
            d = np.sqrt(x * x + y * y + d * d)
        return encode_depth_mm(d).tobytes()
