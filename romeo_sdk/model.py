"""The kinematic model behind a profile: where its URDF is, and its joint map.

The URDF stays inside its pip package (never vendored). Mesh paths in it read
``package://example-robot-data/...``, so consumers need the package's ``share``
folder as a package directory; ``package_dir`` gives it.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from importlib import metadata
from pathlib import Path

import numpy as np

from romeo_sdk.errors import ModelNotFoundError, ProfileError
from romeo_sdk.geometry import make_T, rpy_to_R
from romeo_sdk.profiles.profile import RobotProfile

MODEL_DIR_ENV = "ROMEO_SDK_MODEL_DIR"


@dataclass(frozen=True)
class URDFJoint:
    name: str
    type: str
    parent: str
    child: str
    lower: float
    upper: float
    velocity: float
    effort: float
    T_parent_joint: np.ndarray
    axis: np.ndarray
    mimic: tuple[str, float, float] | None  # (driving joint, multiplier, offset)


def find_share_dir(profile: RobotProfile) -> Path:
    """The folder that contains the profile's URDF path (the package directory)."""
    override = os.environ.get(MODEL_DIR_ENV)
    if override:
        share = Path(override)
        if not (share / profile.model.urdf).is_file():
            raise ModelNotFoundError(
                f"{MODEL_DIR_ENV}={override} does not contain {profile.model.urdf}; "
                f"unset it or point it at the folder that does"
            )
        return share
    dist_name = profile.model.distribution
    try:
        dist = metadata.distribution(dist_name)
    except metadata.PackageNotFoundError:
        raise ModelNotFoundError(
            f"the robot model package '{dist_name}' is not installed, so the "
            f"{profile.name} URDF cannot be found. Run scripts/bootstrap.sh (via scripts/test "
            f"or scripts/demo), or `pip install {dist_name}`, or set {MODEL_DIR_ENV}"
        ) from None
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(profile.model.urdf):
            urdf = Path(str(dist.locate_file(f)))
            share = Path(str(urdf)[: -len(profile.model.urdf)])
            if urdf.is_file():
                return share
    raise ModelNotFoundError(
        f"'{dist_name}' is installed but has no {profile.model.urdf}; reinstall it "
        f"(`pip install --force-reinstall {dist_name}`)"
    )


class KinematicModel:
    """URDF location plus the parsed joint map, for backends and controllers alike."""

    def __init__(self, profile: RobotProfile, share_dir: Path | None = None) -> None:
        self.profile = profile
        self.package_dir = share_dir or find_share_dir(profile)
        self.urdf_path = self.package_dir / profile.model.urdf
        if not self.urdf_path.is_file():
            raise ModelNotFoundError(f"URDF not found: {self.urdf_path}")
        self._check_profile()

    @cached_property
    def joints(self) -> dict[str, URDFJoint]:
        try:
            root = ET.parse(self.urdf_path).getroot()
        except ET.ParseError as e:
            raise ModelNotFoundError(f"{self.urdf_path} is not valid XML: {e}") from None
        out: dict[str, URDFJoint] = {}
        for j in root.findall("joint"):
            lim = j.find("limit")
            org = j.find("origin")
            ax = j.find("axis")
            mim = j.find("mimic")
            xyz = [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
            rpy = [float(v) for v in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()]
            out[j.get("name")] = URDFJoint(
                name=j.get("name"),
                type=j.get("type"),
                parent=j.find("parent").get("link"),
                child=j.find("child").get("link"),
                lower=float(lim.get("lower", 0)) if lim is not None else 0.0,
                upper=float(lim.get("upper", 0)) if lim is not None else 0.0,
                velocity=float(lim.get("velocity", 0)) if lim is not None else 0.0,
                effort=float(lim.get("effort", 0)) if lim is not None else 0.0,
                T_parent_joint=make_T(rpy_to_R(rpy), xyz),
                axis=np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()]),
                mimic=(mim.get("joint"), float(mim.get("multiplier", 1)), float(mim.get("offset", 0)))
                if mim is not None else None,
            )
        return out

    def mimics_of(self, driver: str) -> list[tuple[str, float, float]]:
        """Joints that follow ``driver`` (e.g. the fingers of RHand): (name, multiplier, offset)."""
        return [(j.name, j.mimic[1], j.mimic[2]) for j in self.joints.values()
                if j.mimic is not None and j.mimic[0] == driver]

    def limits(self, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        js = [self.joints[n] for n in names]
        return (np.array([j.lower for j in js]), np.array([j.upper for j in js]),
                np.array([j.velocity for j in js]))

    def _check_profile(self) -> None:
        missing = [n for n in self.profile.controlled_joints() if n not in self.joints]
        if missing:
            raise ProfileError(
                f"profile '{self.profile.name}' names joints its URDF lacks: {', '.join(missing)}"
            )
