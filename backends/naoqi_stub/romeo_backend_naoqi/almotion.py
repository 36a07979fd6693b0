"""ALMotion as NAOqi 2.x serves it: joint control by name or chain, stiffness, hands, Cartesian queries.

Method names, argument order and return shapes are NAOqi's (``../shared/NOTES.md``
section 4), so a script written for a real robot runs against the stub. The
Cartesian calls solve the SDK's own kinematic model; NAOqi's whole-body
balancer and walk are not modelled (``stopMove`` has no walk to stop).
"""

from __future__ import annotations

import math
import threading

import numpy as np
import qi

from romeo_sdk.control.ik import KinematicIK
from romeo_sdk.errors import CommandError
from romeo_sdk.geometry import make_T
from romeo_sdk.model import KinematicModel
from romeo_sdk.profiles.profile import RobotProfile

from .motion import MotionLayer, _fraction, _number
from .naoqi_api import AXIS_MASK_POSITION, FRAME_ROBOT, FRAME_TORSO, FRAME_WORLD


def _rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """NAOqi's 6D rotation: R = Rz(wz) Ry(wy) Rx(wx)."""
    wy = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    return math.atan2(R[2, 1], R[2, 2]), wy, math.atan2(R[1, 0], R[0, 0])


def _R_of(wx: float, wy: float, wz: float) -> np.ndarray:
    cx, sx, cy, sy, cz, sz = math.cos(wx), math.sin(wx), math.cos(wy), math.sin(wy), math.cos(wz), math.sin(wz)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Ry @ Rx


@qi.multiThreaded()
class ALMotion:
    def __init__(self, motion: MotionLayer, profile: RobotProfile, model: KinematicModel) -> None:
        self._m = motion
        self._profile = profile
        self._ik = KinematicIK(model, margin=0.0)
        self._ik_lock = threading.Lock()  # calls run concurrently; the solver's state is one
        heads = list(profile.heads.values())
        self._head_link = model.joints[heads[0].joints[-1]].child if heads else ""
        self._base = profile.model.base_link
        self._torso = profile.naoqi.torso_frame or self._base
        self._awake = True
        self._hands = {g.joint: g for g in profile.grippers.values()}

    # ----------------------------------------------------------- stiffness
    def wakeUp(self) -> None:
        self._m.set_stiffness("Body", 1.0)
        self._awake = True

    def rest(self) -> None:
        """To the profile's ``rest`` posture (if it has one), then every joint limp."""
        posture = self._profile.postures.get("rest")
        if posture:
            names = [n for n in posture if n in self._m.joints]
            self.angleInterpolationWithSpeed(names, [posture[n] for n in names], 0.3)
        self._m.set_stiffness("Body", 0.0)
        self._awake = False

    def robotIsWakeUp(self) -> bool:
        return self._awake

    def setStiffnesses(self, names, stiffnesses) -> None:
        self._m.set_stiffness(names, stiffnesses)

    def getStiffnesses(self, names) -> list:
        return [self._m.stiffness[n] for n in self._m.resolve(names)]

    # --------------------------------------------------------------- joints
    def setAngles(self, names, angles, fractionMaxSpeed) -> None:
        self._m.set_angles(names, angles, fractionMaxSpeed)

    def changeAngles(self, names, changes, fractionMaxSpeed) -> None:
        self._m.set_angles(names, changes, fractionMaxSpeed, relative=True)

    def angleInterpolation(self, names, angleLists, timeLists, isAbsolute) -> None:
        end = self._m.interpolate(names, angleLists, timeLists, isAbsolute)
        joints = self._m.resolve(names)
        self._m.wait_until(lambda: all(n not in self._m.tracks for n in joints), end)

    def angleInterpolationWithSpeed(self, names, targetAngles, maxSpeedFraction) -> None:
        joints = self._m.resolve(names)
        f = _fraction(maxSpeedFraction)
        self._m.set_angles(joints, targetAngles, f)
        with self._m.lock:
            far = max((abs(self._m.targets[n] - self._m.actuators[n]) / (f * self._m.joints[n].velocity)
                       for n in joints), default=0.0)
            deadline = self._m.time + far
        self._m.wait_until(lambda: self._m.settled(joints), deadline)

    def getAngles(self, names, useSensors) -> list:
        joints = self._m.resolve(names)
        if bool(useSensors):
            src = self._m.sensors  # a whole dict per cycle: read without waiting for the cycle
            return [float(src[n]) for n in joints]
        with self._m.lock:
            return [float(self._m.actuators[n]) for n in joints]

    def getLimits(self, name) -> list:
        return [[j.lower, j.upper, j.velocity, j.effort] for j in (self._m.joints[n] for n in self._m.resolve(name))]

    def getBodyNames(self, name) -> list:
        return self._m.resolve(name)

    def getMotionCycleTime(self) -> int:
        return round(self._m.cycle * 1000)

    def killAll(self) -> None:
        self._m.stop()

    def stopMove(self) -> None:
        """No walk is modelled: nothing to stop (joint motions carry on, as on NAOqi)."""

    # ---------------------------------------------------------------- hands
    def _hand(self, handName) -> str:
        if handName not in self._hands:
            raise CommandError(f"unknown hand '{handName}'; this robot has {', '.join(self._hands)}")
        return handName

    def openHand(self, handName) -> None:
        self.angleInterpolationWithSpeed(self._hand(handName), 1.0, 1.0)

    def closeHand(self, handName) -> None:
        """Closes until the fingers stop: on an object, the hand's sensor stays above 0 (it holds)."""
        self.angleInterpolationWithSpeed(self._hand(handName), 0.0, 1.0)

    # ------------------------------------------------------------ Cartesian
    def _T_space_base(self, space) -> np.ndarray:
        s = int(_number(space, "space"))
        if s == FRAME_TORSO:
            return np.linalg.inv(self._ik.T_base(self._torso))
        if s in (FRAME_ROBOT, FRAME_WORLD):  # the base's own axes, on the floor (a fixed robot: world = robot)
            T = np.eye(4)
            T[2, 3] = -self._ik.T_base(self._profile.model.floor_frame)[2, 3]
            return T
        raise CommandError(f"space must be FRAME_TORSO 0, FRAME_WORLD 1 or FRAME_ROBOT 2, got {space!r}")

    def _frame(self, name) -> str:
        if not isinstance(name, str):
            raise CommandError(f"an effector name must be a string, got {name!r}")
        for arm in self._profile.arms.values():
            if name in self._m.chains and set(self._m.chains[name]) & set(arm.joints):
                return arm.tip_frame
        if name == "Head" and self._head_link:
            return self._head_link
        if name == "Torso":
            return self._torso
        if self._ik.model.existFrame(name):
            return name
        raise CommandError(f"unknown effector or frame '{name}'; try RArm, LArm, Head, Torso or a link name")

    def _fk(self, name, space, useSensors) -> np.ndarray:
        frame = self._frame(name)
        with self._m.lock:
            q = dict(self._m.sensors if bool(useSensors) else self._m.actuators)
        with self._ik_lock:
            self._ik.set(q)
            return self._T_space_base(space) @ self._ik.T_base(frame)

    def getTransform(self, name, space, useSensors) -> list:
        return [float(x) for x in self._fk(name, space, useSensors).reshape(-1)]

    def getPosition(self, name, space, useSensors) -> list:
        T = self._fk(name, space, useSensors)
        return [float(x) for x in T[:3, 3]] + list(_rpy_of(T[:3, :3]))

    def _solve(self, effector, space, position, mask, seed: dict[str, float] | None = None
               ) -> tuple[list[str], list[float]]:
        """Joint angles of the effector's chain that bring it to a 6D ``position`` (``mask`` picks the axes)."""
        p = [_number(v, "a position") for v in position] if isinstance(position, (list, tuple)) else []
        if len(p) != 6:
            raise CommandError(f"a position is [x, y, z, wx, wy, wz], got {position!r}")
        frame = self._frame(effector)
        chain = [n for n in self._m.chains.get(effector, ()) if not self._m.joints[n].hand]
        if not chain:
            raise CommandError(f"'{effector}' is no chain this robot can move (chains: {', '.join(self._m.chains)})")
        rot = 0.3 if int(_number(mask, "axisMask")) & ~AXIS_MASK_POSITION else 0.0
        with self._m.lock:
            q = dict(self._m.actuators)
        with self._ik_lock:
            self._ik.set(q)
            T_space_base = self._T_space_base(space)  # the space where the robot is now
            self._ik.set(seed or {})  # a path's waypoint starts from the one before
            T_target = np.linalg.inv(T_space_base) @ make_T(_R_of(*p[3:]), np.array(p[:3]))
            self._ik.reach(frame, chain, T_target, rot_weight=rot)
            sol = self._ik.positions(chain)
        return chain, [sol[n] for n in chain]

    def setPositions(self, effectorNames, spaces, positions, fractionMaxSpeed, axisMasks) -> None:
        names = [effectorNames] if isinstance(effectorNames, str) else list(effectorNames)
        many = len(names) > 1
        for i, eff in enumerate(names):
            chain, q = self._solve(eff, spaces[i] if many else spaces, positions[i] if many else positions,
                                   axisMasks[i] if many else axisMasks)
            self._m.set_angles(chain, q, fractionMaxSpeed)

    def positionInterpolations(self, effectorNames, taskSpaces, paths, axisMasks, relativeTimes) -> None:
        """Each effector through its 6D waypoints at its times (the joint path between them is linear)."""
        names = [effectorNames] if isinstance(effectorNames, str) else list(effectorNames)
        many = len(names) > 1
        joints: list[str] = []
        keys: list[list[float]] = []
        times: list[list[float]] = []
        for i, eff in enumerate(names):
            path = paths[i] if many else paths
            ts = relativeTimes[i] if many else relativeTimes
            if path and not isinstance(path[0], (list, tuple)):
                path, ts = [path], ts if isinstance(ts, (list, tuple)) else [ts]
            per_joint: dict[str, list[float]] = {}
            chain: list[str] = []
            seed: dict[str, float] = {}
            for wp in path:
                chain, q = self._solve(eff, taskSpaces[i] if many else taskSpaces, wp,
                                       axisMasks[i] if many else axisMasks, seed)
                seed = dict(zip(chain, q, strict=True))
                for n, v in seed.items():
                    per_joint.setdefault(n, []).append(v)
            for n in chain:
                joints.append(n)
                keys.append(per_joint[n])
                times.append(list(ts))
        self.angleInterpolation(joints, keys, times, True)
