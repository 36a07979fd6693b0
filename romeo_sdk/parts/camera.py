"""Camera part: resolution selection and the optical frame, on a backend's renderer or driver."""

from __future__ import annotations

import numpy as np

from romeo_sdk.errors import CommandError
from romeo_sdk.geometry import make_T, rpy_to_R
from romeo_sdk.hardware import Hardware
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame, RGBDSensor
from romeo_sdk.profiles.profile import CameraSpec


def T_frame_optical(spec: CameraSpec) -> np.ndarray:
    """Optical frame (x right, y down, z forward) in the model's camera frame."""
    return make_T(rpy_to_R(spec.optical_rpy))


def intrinsics_for(spec: CameraSpec, resolution: str) -> CameraIntrinsics:
    """The profile's optics at one of its resolutions."""
    if resolution not in spec.resolutions:
        raise CommandError(
            f"camera '{spec.name}' has no resolution '{resolution}'; "
            f"choose one of {', '.join(spec.resolutions)}"
        )
    full = CameraIntrinsics(spec.width, spec.height, spec.fx, spec.fy, (spec.width - 1) / 2,
                            (spec.height - 1) / 2, spec.min_range, spec.max_range)
    w, h = spec.resolutions[resolution]
    return full.scaled(w, h)


class Camera(RGBDSensor):
    def __init__(self, spec: CameraSpec, hw: Hardware) -> None:
        self.name = spec.name
        self.spec = spec
        self._hw = hw
        self._resolution = spec.default_resolution
        self._T_frame_optical = T_frame_optical(spec)

    @property
    def resolution(self) -> str:
        return self._resolution

    def set_resolution(self, name: str) -> None:
        intrinsics_for(self.spec, name)  # validates
        self._resolution = name

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._hw.camera_intrinsics(self.name, self._resolution)

    def T_base_camera(self) -> np.ndarray:
        return self._hw.T_base_frame(self.spec.frame) @ self._T_frame_optical

    def read(self) -> RGBDFrame:
        return self._hw.read_rgbd(self.name, self._resolution)
