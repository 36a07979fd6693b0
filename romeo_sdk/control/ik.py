"""Kinematic inverse kinematics: damped least squares on pinocchio, joint limits clamped.

Two users. Apps *plan* with it (is this grasp, and the arc after it,
reachable? which joint configuration should the arm start the QP from?),
because the whole-body QP is a local method that can stall at a wrist limit
a different elbow would have avoided. Evaluations *build scenes* with it (a
hand on the handle, a head aimed at it) and teleport them. It never moves the
robot: motion goes through the QP and the safety layer.
"""

from __future__ import annotations

import numpy as np

from romeo_sdk.model import KinematicModel

STALL_WINDOW = 20  # iterations over which the weighted error must fall ...
STALL_GAIN = 1e-4  # ... by this much (m, or rad times the rotation weight), or the solve stops


class KinematicIK:
    def __init__(self, model: KinematicModel, margin: float = 0.03) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(model.urdf_path))
        self.data = self.model.createData()
        self.q = pin.neutral(self.model)
        self.margin = margin  # rad kept clear of every position limit
        self.bounds: dict[str, tuple[float, float]] = {}  # narrower ranges a task asks for (rad)

    def _idx(self, names) -> list[int]:
        return [self.model.joints[self.model.getJointId(n)].idx_q for n in names]

    def set(self, positions: dict[str, float]) -> None:
        for n, v in positions.items():
            jid = self.model.getJointId(n)
            if jid < self.model.njoints:
                self.q[self.model.joints[jid].idx_q] = v

    def T_base(self, frame: str) -> np.ndarray:
        pin = self.pin
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous.copy()

    def _jacobian(self, frame: str, cols: list[int]) -> np.ndarray:
        pin = self.pin
        pin.computeJointJacobians(self.model, self.data, self.q)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        J = pin.getFrameJacobian(self.model, self.data, self.model.getFrameId(frame),
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return J[:, cols]

    def reach(self, frame: str, joints, T_target: np.ndarray, rot_weight: float = 0.3,
              iterations: int = 200) -> float:
        """Move ``joints`` so ``frame`` approaches ``T_target`` (base frame); returns the position error."""
        pin = self.pin
        idx = self._idx(joints)
        lo = self.model.lowerPositionLimit[idx] + self.margin
        hi = self.model.upperPositionLimit[idx] - self.margin
        for k, n in enumerate(joints):
            if n in self.bounds:
                lo[k], hi[k] = max(lo[k], self.bounds[n][0]), min(hi[k], self.bounds[n][1])
                hi[k] = max(hi[k], lo[k])
        W = np.diag([1, 1, 1, rot_weight, rot_weight, rot_weight])
        window: list[float] = []
        for _ in range(iterations):
            T = self.T_base(frame)
            e_p = T_target[:3, 3] - T[:3, 3]
            e_r = pin.log3(T_target[:3, :3] @ T[:3, :3].T)
            e = W @ np.concatenate([e_p, e_r])
            if np.linalg.norm(e_p) < 1e-3 and np.linalg.norm(e_r) * rot_weight < 1e-3:
                break
            # stalled against the joint limits (an unreachable target): more iterations only cost time
            window.append(float(np.linalg.norm(e)))
            if len(window) > STALL_WINDOW and window[-STALL_WINDOW - 1] - window[-1] < STALL_GAIN:
                break
            J = W @ self._jacobian(frame, idx)
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(6), e)
            self.q[idx] = np.clip(self.q[idx] + np.clip(dq, -0.2, 0.2), lo, hi)
        return float(np.linalg.norm(T_target[:3, 3] - self.T_base(frame)[:3, 3]))

    def aim(self, frame: str, T_frame_optical: np.ndarray, joints, target: np.ndarray,
            iterations: int = 60) -> float:
        """Turn ``joints`` so the optical axis points at ``target`` (base frame); returns the angle (rad)."""
        idx = self._idx(joints)
        lo = self.model.lowerPositionLimit[idx] + 0.02
        hi = self.model.upperPositionLimit[idx] - 0.02
        ang = np.pi
        for _ in range(iterations):
            T = self.T_base(frame) @ T_frame_optical
            d = target - T[:3, 3]
            d /= np.linalg.norm(d)
            z = T[:3, 2]
            ang = float(np.arccos(np.clip(z @ d, -1, 1)))
            if ang < 1e-3:
                break
            w = np.cross(z, d)  # rotation that would align z with d
            J = self._jacobian(frame, idx)[3:]
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(3), w)
            self.q[idx] = np.clip(self.q[idx] + np.clip(dq, -0.2, 0.2), lo, hi)
        return ang

    def limits(self, joints) -> dict[str, tuple[float, float]]:
        """The model's position limits (rad), without the margin or any task's bounds."""
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        return {n: (float(lo[i]), float(hi[i])) for n, i in zip(joints, self._idx(joints), strict=True)}

    def positions(self, joints) -> dict[str, float]:
        return {n: float(self.q[i]) for n, i in zip(joints, self._idx(joints), strict=True)}
