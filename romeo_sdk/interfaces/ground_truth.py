"""Simulator-only ground truth, on its own interface.

Evaluation and tests read it. Apps and perception must never need it: on a real
robot or a replay there is none, and ``Robot.ground_truth`` is ``None``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from romeo_sdk.interfaces.camera import RGBDFrame


class GroundTruth(ABC):
    @abstractmethod
    def hinge_angle(self) -> float:
        """Door opening angle (rad), 0 = closed, positive = open."""

    @abstractmethod
    def handle_angle(self) -> float:
        """Handle turn (rad), 0 = at rest, positive = towards unlatching."""

    @abstractmethod
    def latched(self) -> bool:
        """True while the latch bolt holds the door shut."""

    @abstractmethod
    def T_base_handle(self) -> np.ndarray:
        """Handle frame in the robot base frame: origin on the rotation axis at the door
        face, x along the lever toward its free end, z the door normal toward the robot."""

    @abstractmethod
    def T_base_hand(self, arm: str | None = None) -> np.ndarray:
        """True hand (gripper) frame of ``arm`` (default: the profile's first) in the robot base frame."""

    @abstractmethod
    def T_world_base(self) -> np.ndarray:
        """Robot base frame in the world frame."""

    @abstractmethod
    def grasped(self) -> bool:
        """True while the simulator's grasp holds the handle."""

    @abstractmethod
    def self_collisions(self) -> list[tuple[str, str]]:
        """Pairs of the profile's self-collision links that touch right now (an evaluator's check)."""

    def touching(self) -> bool:
        """True while the robot touches anything of the world (door, wall, floor): a probe of the safety
        layer counts only what the arm did on its own. A simulator that cannot say raises."""
        raise NotImplementedError(f"{type(self).__name__} cannot say whether the robot touches the world")

    @abstractmethod
    def swing_clearance(self, angle: float) -> float:
        """How near (m) the door panel, swung open to ``angle`` rad, comes to the robot as it stands now.

        Negative where the panel would pass through the robot. A scene
        builder's question (does the door the robot is to open hit it when
        open?), asked before an episode: the door is put back where it was.
        """

    @abstractmethod
    def overview_image(self, width: int = 800, height: int = 600) -> np.ndarray:
        """A third-person RGB view (uint8 HxWx3) of robot and door, for people to look at."""

    # ---- evaluation scenes: a simulator can pose its camera and robot freely
    @abstractmethod
    def render_camera(self, T_base_camera: np.ndarray, resolution: str = "vga", frames: int = 1,
                      light: dict | None = None) -> list[RGBDFrame]:
        """The robot's depth camera as if its optical frame were at ``T_base_camera``.

        One render, returned as ``frames`` frames with independent sensor noise (a
        perception evaluation needs consecutive frames of one view without paying
        for a render each). ``light`` may set ``direction``, ``ambient``,
        ``diffuse`` and ``specular`` of the RGB shading.
        """

    @abstractmethod
    def set_joint_positions(self, positions: dict[str, float]) -> None:
        """Teleport joints and hold them there: builds evaluation scenes, bypassing
        the safety layer, so nothing but evaluation code may call it."""
