"""NAOqi 2.x's numbers and shapes, shared by the stub (which serves them) and the ``naoqi://`` backend.

Only documented values live here: resolutions, colour spaces, frame spaces,
the ALMemory joint keys and the layout of ``getImageRemote``'s answer. Both
sides read them from this one place, so they cannot drift apart.
"""

from __future__ import annotations

import numpy as np

from romeo_sdk.errors import CommandError

# ALVideoDevice resolutions: index -> (name, width, height)
RESOLUTIONS: dict[int, tuple[str, int, int]] = {
    0: ("kQQVGA", 160, 120),
    1: ("kQVGA", 320, 240),
    2: ("kVGA", 640, 480),
    3: ("k4VGA", 1280, 960),
}
K_QVGA, K_VGA = 1, 2

# ALVideoDevice colour spaces: index -> (name, layers, dtype of one layer)
K_RGB, K_BGR, K_DEPTH, K_XYZ, K_DISTANCE, K_RAW_DEPTH = 11, 13, 17, 19, 21, 23
COLOR_SPACES: dict[int, tuple[str, int, str]] = {
    K_RGB: ("kRGB", 3, "u1"),
    K_BGR: ("kBGR", 3, "u1"),
    K_DEPTH: ("kDepth", 2, "u1"),      # one uint16 (mm along the optical axis) per pixel: two byte layers
    K_XYZ: ("kXYZ", 3, "f4"),          # three float32 per pixel: x, y, z (m) in the optical frame
    K_DISTANCE: ("kDistance", 2, "u1"),  # one uint16 (mm along the ray) per pixel
    K_RAW_DEPTH: ("kRawDepth", 2, "u1"),
}

# ALMotion frame spaces and axis masks
FRAME_TORSO, FRAME_WORLD, FRAME_ROBOT = 0, 1, 2
AXIS_MASK_POSITION, AXIS_MASK_ALL = 7, 63

# getImageRemote's 12 fields, in order
IMAGE_FIELDS = ("width", "height", "layers", "colorspace", "sec", "usec", "data", "camera",
                "left", "top", "right", "bottom")
IMAGE_SIGNATURE = "(iiiiiiriffff)"  # 'r': the data travels as a raw buffer, not a string

MAX_SUBSCRIBERS_PER_NAME = 6


def sensor_key(joint: str) -> str:
    return f"Device/SubDeviceList/{joint}/Position/Sensor/Value"


def actuator_key(joint: str) -> str:
    return f"Device/SubDeviceList/{joint}/Position/Actuator/Value"


def resolution_size(index: int) -> tuple[int, int]:
    if index not in RESOLUTIONS:
        names = ", ".join(f"{n} {i}" for i, (n, _, _) in RESOLUTIONS.items())
        raise CommandError(f"unknown resolution {index!r}; NAOqi's are {names}")
    _, w, h = RESOLUTIONS[index]
    return w, h


def resolution_of(width: int, height: int) -> int:
    """The NAOqi resolution index of an image size (the ``naoqi://`` backend asks for the profile's)."""
    for i, (_, w, h) in RESOLUTIONS.items():
        if (w, h) == (width, height):
            return i
    raise CommandError(f"{width}x{height} is no NAOqi resolution (kQQVGA 160x120 ... k4VGA 1280x960)")


def encode_depth_mm(metres: np.ndarray) -> np.ndarray:
    """Depth in metres (NaN where invalid) as NAOqi's uint16 millimetres (0 where invalid)."""
    mm = np.where(np.isfinite(metres), np.rint(metres * 1000.0), 0.0)
    return np.clip(mm, 0, 65535).astype("<u2")


def decode_depth_mm(raw: bytes | memoryview, width: int, height: int) -> np.ndarray:
    """NAOqi's uint16 millimetres as metres, NaN where the sensor gave 0."""
    mm = np.frombuffer(raw, dtype="<u2")
    if mm.size != width * height:
        raise ValueError(f"a {width}x{height} depth image has {width * height * 2} bytes, got {mm.size * 2}")
    m = mm.reshape(height, width).astype(np.float32) / np.float32(1000.0)
    m[mm.reshape(height, width) == 0] = np.nan
    return m
