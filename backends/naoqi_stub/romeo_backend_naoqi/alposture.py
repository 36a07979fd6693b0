"""ALRobotPosture over the profile's postures (the robot's own, by name)."""

from __future__ import annotations

import qi

from romeo_sdk.errors import CommandError
from romeo_sdk.profiles.profile import RobotProfile

from .almotion import ALMotion
from .motion import MotionLayer

POSTURE_TOLERANCE = 0.05  # rad: within this of every joint a posture sets, the robot is in it


@qi.multiThreaded()
class ALRobotPosture:
    def __init__(self, motion: MotionLayer, almotion: ALMotion, profile: RobotProfile) -> None:
        self._m, self._almotion = motion, almotion
        self._postures = {n: {j: v for j, v in p.items() if j in motion.joints} for n, p in profile.postures.items()}

    def getPostureList(self) -> list:
        return list(self._postures)

    def goToPosture(self, postureName, maxSpeedFraction) -> bool:
        if postureName not in self._postures:
            raise CommandError(f"unknown posture '{postureName}'; this robot has {', '.join(self._postures)}")
        p = self._postures[postureName]
        self._almotion.angleInterpolationWithSpeed(list(p), list(p.values()), maxSpeedFraction)
        return self.getPosture() == postureName

    def getPosture(self) -> str:
        with self._m.lock:
            q = dict(self._m.sensors)
        for name, p in self._postures.items():
            if p and all(abs(q[j] - v) <= POSTURE_TOLERANCE for j, v in p.items()):
                return name
        return "Unknown"

    def stopMove(self) -> None:
        self._almotion.killAll()
