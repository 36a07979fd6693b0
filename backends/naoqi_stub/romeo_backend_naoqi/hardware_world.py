"""A world made of any SDK backend's ``Hardware``: the PyBullet door scene behind the NAOqi protocol.

The stub's motion layer sends position setpoints once per cycle, as a robot's
DCM does to its motor boards; here each becomes the ``Hardware``'s position
command, so a joint is servoed on its setpoint path and held at its last
setpoint, against whatever load.
"""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np

from romeo_sdk.errors import CommandError
from romeo_sdk.hardware import BackendOptions, Hardware
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile

from .world import World, profile_joints


class HardwareWorld(World):
    """``uri`` (``pybullet``, ``pybullet?renderer=egl``) opened as an SDK backend with ``world`` (a door spec).

    A joint with stiffness 0 is held where it is: an SDK ``Hardware`` has no
    torque-off command, so the stub cannot let such a joint fall under gravity.
    """

    def __init__(self, uri: str, profile: RobotProfile, model: KinematicModel, world: object = None,
                 seed: int = 0) -> None:
        from romeo_sdk.registry import load_backend, parse_uri

        parsed = parse_uri(uri)
        self.hw: Hardware = load_backend(parsed.scheme).create(
            parsed, BackendOptions(profile=profile, model=model, seed=seed, world=world))
        if self.hw.clock_step is None:
            raise CommandError(f"the stub's world must be a simulator with its own clock; {uri!r} runs on "
                               "wall time (a robot is driven through naoqi:// itself, not through a stub)")
        frozen = set(profile.model.sim_frozen)
        names = tuple(n for n in profile.controlled_joints() if n not in frozen)
        self.joints = profile_joints(profile, model, names)
        self.profile = profile
        self._arm_joints = tuple(n for n, j in self.joints.items() if not j.hand)
        self._hand_cmd: dict[str, float] = {}
        self._sent: dict[str, float] = {}  # the position setpoint each stiff joint's motor holds

    def start(self) -> None:
        self.hw.connect()

    def close(self) -> None:
        self.hw.disconnect()

    def read_sensors(self) -> dict[str, float]:
        st = self.hw.read_joints(self._arm_joints)
        out = dict(zip(st.names, (float(q) for q in st.position), strict=True))
        for n, j in self.joints.items():
            if j.hand:
                out[n] = float(self.hw.read_hand(n))
        return out

    def write_actuators(self, values: Mapping[str, float], dt: float) -> None:
        # only setpoints that changed: a motor keeps its last command, and each one costs a call
        stiff = [n for n in self._arm_joints if n in values and self._sent.get(n) != values[n]]
        limp = [n for n in self._arm_joints if n not in values and n in self._sent]
        self._sent.update((n, values[n]) for n in stiff)
        for n in limp:
            del self._sent[n]
        if stiff:
            # a position servo anchored at each setpoint: it holds a joint against a load (the arm's
            # weight on a held lever) where a velocity servo re-anchored at the joint would let it creep
            self.hw.command_positions(stiff, np.array([float(values[n]) for n in stiff]),
                                      np.array([self.joints[n].velocity for n in stiff]))
        if limp:  # held where they are (see the class docstring)
            self.hw.command_velocities(limp, np.zeros(len(limp)))
        for n, j in self.joints.items():
            if j.hand and n in values and self._hand_cmd.get(n) != values[n]:
                self._hand_cmd[n] = float(values[n])
                # the motion layer ramps the aperture already; the hand follows at its own top speed
                self.hw.command_hand(n, float(values[n]), j.velocity)

    def advance(self, dt: float) -> None:
        self.hw.clock.sleep(dt)

    def image(self, camera: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        spec = self.profile.cameras[camera]
        sizes = sorted(spec.resolutions.items(), key=lambda kv: kv[1][0])
        exact = next((r for r, s in sizes if s == (width, height)), None)
        # a size the profile lacks comes from the smallest one at least as large (or the largest), resized
        res = exact or next((r for r, s in sizes if s[0] >= width), sizes[-1][0])
        f = self.hw.read_rgbd(camera, res)
        if exact:
            return f.rgb, f.depth
        rgb = cv2.resize(f.rgb, (width, height), interpolation=cv2.INTER_AREA)
        depth = cv2.resize(f.depth, (width, height), interpolation=cv2.INTER_NEAREST)
        return rgb, depth

    def ground_truth(self, name: str) -> object:
        gt = self.hw.ground_truth()
        if gt is None:
            return super().ground_truth(name)
        value = getattr(gt, name)()
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, list):  # self-collision pairs
            return [list(v) for v in value]
        return value
