"""What the simulator knows and a robot does not: for evaluations and tests, never for an app."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from romeo_backend_pybullet.door_world import DoorWorld
from romeo_sdk.geometry import inv_T
from romeo_sdk.interfaces.camera import RGBDFrame
from romeo_sdk.interfaces.ground_truth import GroundTruth
from romeo_sdk.profiles.profile import RobotProfile


class Simulation(Protocol):
    """What the judge reads of the simulated robot.

    Typed here, not as the hardware class, so that this module does not
    import the module that builds it (the two would import each other).
    """

    p: Any
    robot: int
    world: DoorWorld
    profile: RobotProfile
    link_index: dict[str, int]
    grasp_cid: int | None
    T_world_base: np.ndarray

    def T_base_frame(self, frame: str) -> np.ndarray: ...
    def collision_copy(self) -> tuple[Any, int]: ...
    def render_overview(self, width: int, height: int) -> np.ndarray: ...
    def render_frames(self, camera: str, resolution: str, T_base_cam: np.ndarray, count: int,
                      light: dict | None) -> list[RGBDFrame]: ...
    def set_joint_positions(self, positions: dict[str, float]) -> None: ...


class PyBulletGroundTruth(GroundTruth):
    def __init__(self, hw: Simulation) -> None:
        self._hw = hw

    def hinge_angle(self) -> float:
        return self._hw.world.hinge_angle()

    def handle_angle(self) -> float:
        return self._hw.world.handle_angle()

    def latched(self) -> bool:
        return self._hw.world.latched

    def touching(self) -> bool:
        # contact points of the last step: a query of the simulation's own results, which changes nothing
        return bool(self._hw.p.getContactPoints(bodyA=self._hw.robot))

    def T_world_base(self) -> np.ndarray:
        return self._hw.T_world_base.copy()

    def T_base_handle(self) -> np.ndarray:
        return inv_T(self._hw.T_world_base) @ self._hw.world.T_world_handle()

    def T_base_hand(self, arm: str | None = None) -> np.ndarray:
        arms = self._hw.profile.arms
        return self._hw.T_base_frame(arms[arm or next(iter(arms))].tip_frame)

    def self_collisions(self) -> list[tuple[str, str]]:
        """Touching pairs, asked of a kinematic copy of the robot in a client of its own.

        Asked of the simulated robot, the queries changed the simulation:
        the same seeded episode judged every 10 ticks diverged from one never
        judged, and with it from run to run (the judge must only watch).
        """
        hw = self._hw
        c, body = hw.collision_copy()
        pairs, idx = self._pair_links()
        for i, st in zip(idx, hw.p.getJointStates(hw.robot, idx), strict=True):
            c.resetJointState(body, i, st[0])
        return [(a, b) for a, b, ia, ib in pairs if c.getClosestPoints(body, body, 0.0, ia, ib)]

    def _pair_links(self) -> tuple[list[tuple[str, str, int, int]], list[int]]:
        """The profile's pairs with their link indices, and the joints that place those links.

        Only those joints are copied to the collision copy: copying all 81
        (most of them fingers) took two thirds of each query's 0.9 ms, run every
        10 ticks of an eval episode.
        """
        cache = self.__dict__.get("_pairs")
        if cache is None:
            hw = self._hw
            pairs = [(a, b, hw.link_index[a], hw.link_index[b]) for a, b in hw.profile.self_collision_pairs()
                     if a in hw.link_index and b in hw.link_index]
            joints: set[int] = set()
            for _, _, *links in pairs:
                for i in links:
                    while i >= 0 and i not in joints:  # a link's own joint, then its parents' up to the base
                        joints.add(i)
                        i = hw.p.getJointInfo(hw.robot, i)[16]
            cache = self._pairs = (pairs, sorted(joints))
        return cache

    def grasped(self) -> bool:
        return self._hw.grasp_cid is not None

    def swing_clearance(self, angle: float) -> float:
        return self._hw.world.swing_clearance(self._hw.robot, angle)

    def overview_image(self, width: int = 800, height: int = 600) -> np.ndarray:
        return self._hw.render_overview(width, height)

    def render_camera(self, T_base_camera: np.ndarray, resolution: str = "vga", frames: int = 1,
                      light: dict | None = None) -> list[RGBDFrame]:
        camera = next(iter(self._hw.profile.cameras))
        return self._hw.render_frames(camera, resolution, np.asarray(T_base_camera, float), frames, light)

    def set_joint_positions(self, positions: dict[str, float]) -> None:
        self._hw.set_joint_positions(positions)
