"""The PyBullet backend: ``pybullet`` or ``pybullet?gui=1`` (options: ``noise=0``,
``physics_hz=200``, ``joint_offsets=1`` for a seeded per-joint encoder bias of up to
2 deg, or ``joint_offsets=<deg>``, ``renderer=tiny|egl|raycast``).

Renderers. ``tiny`` (the default) is PyBullet's TinyRenderer, on one core;
``egl`` is PyBullet's EGL plugin on whatever OpenGL driver the machine has
(Mesa's llvmpipe, on several cores, where there is no GPU); ``raycast`` casts a
ray per pixel into open3d's Embree scene (raycast.py). Their depth images
agree to tens of micrometres; the EGL plugin shades by its own fixed light, so
its colours are brighter. ``romeo bench sim`` measures them side by side.

Robot. ROMEO from the profile's URDF (light render meshes, original collision
meshes), fixed-base, lifted so its sole touches the floor, placed relative to
the handle as the DoorSpec says. A joint commanded to move runs a position
servo whose target advances at the commanded rate (it tracks the rate, holds
against gravity, never sprints); a joint commanded to 0 holds where it
stopped; every other joint holds the rest posture. The finger servos are
stiffer than the arm's: nothing stops the fingers on a held grip (see below),
and at the arm's gain they flapped by +-0.1 of the aperture the app's grasp
check reads while the arm swung the hand about.

Grasp rule. When the hand is commanded below ``GRASP_CLOSE`` aperture and the
point of the handle's grip segment nearest to the profile's grasp region lies
inside that region (a box in the tip frame) with the grip running along the
profile's grasp axis within its angle, a fixed constraint (max force
``GRIP_FORCE``) ties the handle to the palm, and the fingers stall at the
aperture that encloses the grip. Opening the hand above ``GRASP_CLOSE``
releases it. Hand links do not collide with the handle (the palm's convex hull
would keep the grip out of the hand); they do collide with the door.

Determinism. Fixed physics step, deterministic overlapping pairs, and a noise
generator seeded from the backend seed: one seed gives the same frames and the
same joint trajectory, bit for bit.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

from romeo_backend_pybullet.camera import (
    PIXEL_OFFSET,
    RENDERERS,
    apply_noise,
    load_egl,
    projection_matrix,
    view_matrix,
    zbuffer_to_depth,
)
from romeo_backend_pybullet.door_world import DoorWorld
from romeo_backend_pybullet.ground_truth import PyBulletGroundTruth
from romeo_backend_pybullet.markers import Markers
from romeo_backend_pybullet.raycast import RaycastRenderer
from romeo_backend_pybullet.render_assets import render_urdf
from romeo_backend_pybullet.sim_clock import SimClock
from romeo_sdk.errors import BackendUnavailableError, CommandError, DoorSpecError, ProfileError
from romeo_sdk.geometry import T_to_pose, inv_T, make_T, pose_to_T, rot_z
from romeo_sdk.hardware import Backend, BackendOptions, BackendURI, Hardware
from romeo_sdk.interfaces.camera import CameraIntrinsics, RGBDFrame
from romeo_sdk.interfaces.ground_truth import GroundTruth
from romeo_sdk.interfaces.joints import JointState
from romeo_sdk.parts.camera import T_frame_optical, intrinsics_for
from romeo_sdk.quiet import quiet_stdout
from romeo_sdk.world.door_spec import DoorSpec

GRASP_CLOSE = 0.5  # aperture below which a closing hand may grasp
GRIP_FORCE = 120.0  # N, max force of the grasp constraint
POSITION_GAIN = 0.3
SERVO_LEAD = 0.005  # rad a velocity-driven servo target may run ahead of its joint
MIN_MOTOR_FORCE = 2.0  # N m, for joints whose URDF effort is 0 (fingers)
FINGER_GAIN = 1.0  # position gain of the finger servos (see the module docstring)
INERTIA_RADIUS = 0.02  # m, smallest radius of gyration a robot link is simulated with
ROBOT_GROUP, WORLD_GROUP = 2, 1  # collision filter groups (PyBullet's bodies start in group 1)
RENDER_NEAR_FAR = 0.05  # the render near plane; the sensor's min range clips later
DEFAULT_LIGHT = {"direction": (1.0, -0.6, 2.0), "ambient": 0.6, "diffuse": 0.35, "specular": 0.05}


class PyBulletHardware(Hardware):
    def __init__(self, uri: BackendURI, options: BackendOptions) -> None:
        self.uri, self.options = uri, options
        self.profile, self.model = options.profile, options.model
        spec = options.world if options.world is not None else DoorSpec.random(options.seed)
        if not isinstance(spec, DoorSpec):
            raise DoorSpecError(f"the pybullet backend needs a DoorSpec world, got {type(spec).__name__}")
        self.spec = spec.validate()
        self.gui = uri.flag("gui")
        self.renderer = uri.query.get("renderer", "tiny")
        if self.renderer not in RENDERERS:
            raise CommandError(f"renderer {self.renderer!r} unknown; choose one of {', '.join(RENDERERS)} "
                               f"(for example pybullet?renderer=egl)")
        self.noise = uri.flag("noise", True)
        # joint-offset error model: encoders read the true angle plus a seeded per-joint bias,
        # so forward kinematics misses the true hand pose, as on ROMEO's cable-driven joints
        raw = uri.query.get("joint_offsets", "0")
        try:
            self.offset_deg = 2.0 if raw.lower() in ("1", "true", "yes", "on") else float(raw)
        except ValueError:
            raise CommandError(f"joint_offsets must be 1 (= 2 deg) or a bound in degrees, got {raw!r}") from None
        if not 0.0 <= self.offset_deg <= 10.0:
            raise CommandError(f"joint_offsets {self.offset_deg} deg outside 0-10")
        self.bias: dict[str, float] = {}
        try:
            hz = float(uri.query.get("physics_hz", 200))
        except ValueError:
            raise CommandError(f"physics_hz must be a number, got {uri.query['physics_hz']!r}") from None
        if not 50 <= hz <= 2000:
            raise CommandError(f"physics_hz {hz} outside 50-2000")
        self.dt = self.clock_step = 1.0 / hz
        self.steps = 0
        self.clock = SimClock(self)
        self.p = None
        self.grasp_cid: int | None = None
        self._frame_counter = 0
        self._raycast: RaycastRenderer | None = None
        self._gt = PyBulletGroundTruth(self)

    # ----------------------------------------------------------- lifecycle
    def connect(self) -> None:
        try:
            with quiet_stdout():
                import pybullet
                from pybullet_utils.bullet_client import BulletClient
        except ImportError as e:  # pragma: no cover - depends on the install
            raise BackendUnavailableError(f"pybullet is not installed ({e}); run scripts/bootstrap.sh") from e
        self.pb = pybullet
        with quiet_stdout(not self.gui):
            p = self.p = BulletClient(connection_mode=pybullet.GUI if self.gui else pybullet.DIRECT)
        # PyBullet's default 50 solver iterations: with 10 (half the step cost) the arm's
        # light links lagged their velocity commands by up to 30%, which a servo loop feels
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=50,
                                    deterministicOverlappingPairs=1)
        p.setGravity(0, 0, -9.81)
        if self.renderer == "egl":
            try:
                load_egl(p)
            except BackendUnavailableError:
                self.disconnect()
                raise
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0)
        self.rng = np.random.default_rng(self.options.seed)
        self.world = DoorWorld(p, self.spec, mesh_files=self.renderer != "tiny")
        self._load_robot()
        self._render_cache: dict[str, tuple[int, RGBDFrame]] = {}
        if self.offset_deg > 0:
            # one draw per joint, keyed by its name: a part added to the profile (the left arm)
            # must not change the offsets of the joints that were there before
            hands = {g.joint for g in self.profile.grippers.values()}
            for n in self.profile.controlled_joints():
                if n not in hands:
                    rng = np.random.default_rng([self.options.seed or 0, 20260213, zlib.crc32(n.encode())])
                    self.bias[n] = float(np.radians(rng.uniform(-self.offset_deg, self.offset_deg)))

    def disconnect(self) -> None:
        copy = getattr(self, "_collision_copy", None)
        if copy is not None:
            self._collision_copy = None
            copy[0].disconnect()
        if self.p is not None:
            try:
                with quiet_stdout(self.renderer != "tiny", stderr=True):  # the EGL plugin's goodbye
                    self.p.disconnect()
            finally:
                self.p = None

    # ---------------------------------------------------------------- robot
    def collision_copy(self):
        """A second physics client holding the robot alone, for queries that must not touch the simulation."""
        if self._collision_copy is None:
            from pybullet_utils.bullet_client import BulletClient

            with quiet_stdout():
                c = BulletClient(connection_mode=self.pb.DIRECT)
            self._collision_copy = (c, c.loadURDF(str(self._urdf), [0, 0, 0], useFixedBase=True))
        return self._collision_copy

    def _load_robot(self) -> None:
        p = self.p
        frozen = self.profile.model.sim_frozen
        bad = {n: v for n, v in self.profile.postures.get("rest", {}).items() if n in frozen and v != 0.0}
        if bad:
            raise ProfileError(f"{self.profile.name}: the rest posture moves joints the simulation holds "
                               f"rigid at 0 ({bad}); drop them from model.sim_frozen or from the posture")
        urdf = self._urdf = render_urdf(self.model.urdf_path, self.model.package_dir, frozen=frozen)
        self.frozen = set(frozen)
        self._collision_copy = None
        self.robot = p.loadURDF(str(urdf), [0, 0, 0], useFixedBase=True,
                                flags=p.URDF_ENABLE_CACHED_GRAPHICS_SHAPES)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {self.profile.model.base_link: -1}
        for i in range(p.getNumJoints(self.robot)):
            info = p.getJointInfo(self.robot, i)
            self.joint_index[info[1].decode()] = i
            self.link_index[info[12].decode()] = i
        for i in range(-1, p.getNumJoints(self.robot)):
            p.changeVisualShape(self.robot, i, rgbaColor=[0.92, 0.92, 0.94, 1])
        # rest posture on every movable joint, fingers following their driver
        self.q_target = {n: 0.0 for n, i in self.joint_index.items()
                         if p.getJointInfo(self.robot, i)[2] == p.JOINT_REVOLUTE}
        for n, v in self.profile.postures.get("rest", {}).items():
            self.q_target[n] = v
        self.hand_state = {g.joint: self.q_target.get(g.joint, 1.0) for g in self.profile.grippers.values()}
        self._hand_refresh: set[str] = set()  # hands whose finger targets must be re-sent (see _release)
        self.hand_goal = dict(self.hand_state)
        self.hand_speed = {g.joint: g.speed for g in self.profile.grippers.values()}
        self.mimic = {g.joint: self.model.mimics_of(g.joint) for g in self.profile.grippers.values()}
        for j, h in self.hand_state.items():
            for m, mul, off in self.mimic[j]:
                self.q_target[m] = mul * h + off
        for n, q in self.q_target.items():
            p.resetJointState(self.robot, self.joint_index[n], q)
        self.v_cmd: dict[str, float] = {}
        # place the base: sole on the floor, grip where the spec says
        T_world_base = self._placement()
        p.resetBasePositionAndOrientation(self.robot, *self._pose(T_world_base))
        self.T_world_base = T_world_base
        for n, i in ((n, self.joint_index[n]) for n in self.q_target):
            eff = max(self.model.joints[n].effort, MIN_MOTOR_FORCE)
            p.setJointMotorControl2(self.robot, i, p.POSITION_CONTROL, targetPosition=self.q_target[n],
                                    force=eff, positionGain=POSITION_GAIN)
        self.effort = {n: max(self.model.joints[n].effort, MIN_MOTOR_FORCE) for n in self.q_target}
        self.joint_range = {n: (self.model.joints[n].lower, self.model.joints[n].upper) for n in self.q_target}
        # massless moving links (ROMEO's phalanges) cannot be driven by a motor: give them
        # 10 g, which leaves the arm's dynamics alone
        for n in self.q_target:
            i = self.joint_index[n]
            if p.getDynamicsInfo(self.robot, i)[0] <= 0:
                p.changeDynamics(self.robot, i, mass=0.01, localInertiaDiagonal=[1e-6] * 3)
        # several URDF links (RShoulderPitch, RElbowRoll, NeckYaw...) carry a few hundred grams
        # with inertias of ~1e-7 kg m^2: the solver then cannot make their motors track (a joint
        # commanded 0.2 rad/s moved at 0.13). Floor every inertia at a 2 cm radius of gyration.
        for i in range(p.getNumJoints(self.robot)):
            mass, _, inertia = p.getDynamicsInfo(self.robot, i)[:3]
            if mass > 0:
                floor = mass * INERTIA_RADIUS**2
                if min(inertia) < floor:
                    p.changeDynamics(self.robot, i, localInertiaDiagonal=[max(x, floor) for x in inertia])
        # the URDF gives the hand and finger joints a velocity limit of 0, which PyBullet
        # would obey literally; their speed is set by the hand's travel rate instead
        for n in self.q_target:
            if self.model.joints[n].velocity <= 0:
                p.changeDynamics(self.robot, self.joint_index[n], maxJointVelocity=10.0)
        # the robot's links never collide with each other here (no URDF_USE_SELF_COLLISION), but the
        # broadphase still paired them, sorted the pairs every step and threw them away: a group of
        # their own that meets only the world's (group 1) skips that, an eighth of a physics step
        for ln in range(-1, p.getNumJoints(self.robot)):
            p.setCollisionFilterGroupMask(self.robot, ln, ROBOT_GROUP, WORLD_GROUP)
        for root in self.profile.model.sim_no_collision:
            for ln in self._links_below(root):
                p.setCollisionFilterGroupMask(self.robot, ln, 0, 0)
        self.markers = Markers(p, self.profile, mesh_files=self.renderer != "tiny")
        # hand links never collide with the handle (see the grasp rule)
        for g in self.profile.grippers.values():
            for ln in self._links_below(g.link):
                p.setCollisionFilterPair(self.robot, self.world.door, ln, self.world.HANDLE, 0)

    def _links_below(self, link: str) -> list[int]:
        root = self.link_index[link]
        out = [root]
        for i in range(self.p.getNumJoints(self.robot)):
            parent = self.p.getJointInfo(self.robot, i)[16]
            if parent in out:
                out.append(i)
        return out

    def _placement(self) -> np.ndarray:
        """T_world_base from the spec: grip ``forward`` ahead and ``lateral`` right of the
        shoulder of the profile's arm on the spec's side (or its first arm), the robot facing
        the door (-x_D) turned by ``yaw``."""
        s = self.spec
        arm = self.profile.arm_on(s.robot.shoulder)
        T0 = pose_to_T(*self.p.getBasePositionAndOrientation(self.robot))
        shoulder_b = (inv_T(T0) @ self._T_world_link(arm.joints[0]))[:3, 3]
        sole_b = (inv_T(T0) @ self._T_world_link(self.profile.model.floor_frame))[:3, 3]
        g0, g1 = self.world.grip_segment_world()
        grip = (g0 + g1) / 2
        R = rot_z(np.pi + s.robot.yaw)  # heading -x_D, then yaw
        heading, left = R[:, 0], R[:, 1]
        p_xy = grip - s.robot.forward * heading - (shoulder_b[1] - s.robot.lateral) * left
        return make_T(R, [p_xy[0], p_xy[1], -sole_b[2] + 0.001])

    def _T_world_link(self, name: str) -> np.ndarray:
        idx = self.link_index.get(name)
        if idx is None:
            # a joint name: its child link
            idx = self.joint_index[name]
        if idx == -1:
            return pose_to_T(*self.p.getBasePositionAndOrientation(self.robot))
        st = self.p.getLinkState(self.robot, idx, computeForwardKinematics=True)
        return pose_to_T(st[4], st[5])

    @staticmethod
    def _pose(T: np.ndarray):
        return T_to_pose(T)

    # ---------------------------------------------------------------- time
    def step(self, n: int) -> None:
        p = self.p
        for _ in range(n):
            self._integrate()
            self.world.step()
            p.stepSimulation()
            self.steps += 1
        self._update_grasp()

    def _integrate(self) -> None:
        """One physics step of the joint servos: moving joints and the hands (fingers follow RHand).

        A joint commanded a velocity runs a position servo on a target that advances
        at that velocity (as a real servo driven by velocity commands does): it tracks
        the rate, holds against gravity without drift, and never sprints to catch up,
        because the target is never more than the commanded motion ahead.
        """
        p, dt = self.p, self.dt
        moved_idx, moved_q, moved_v, moved_f, moved_g = [], [], [], [], []
        moving = [(n, v) for n, v in self.v_cmd.items() if v != 0.0]
        if moving:
            states = p.getJointStates(self.robot, [self.joint_index[n] for n, _ in moving])
            for (n, v), st in zip(moving, states, strict=True):
                lo, hi = self.joint_range[n]
                # the target may lead the joint by SERVO_LEAD at most: enough to hold a load,
                # too little for the servo to sprint after a joint that fell behind
                q = st[0]
                t = min(q + SERVO_LEAD, max(q - SERVO_LEAD, self.q_target[n] + v * dt))
                self.q_target[n] = min(hi, max(lo, t))
                moved_idx.append(self.joint_index[n])
                moved_q.append(self.q_target[n])
                moved_v.append(v)
                moved_f.append(self.effort[n])
                moved_g.append(POSITION_GAIN)
        for j, h in self.hand_state.items():
            goal = self.hand_goal[j]
            if h != goal or j in self._hand_refresh:
                self._hand_refresh.discard(j)
                step = self.hand_speed[j] * dt
                h = goal if abs(goal - h) <= step else h + np.sign(goal - h) * step
                self.hand_state[j] = h
                stall = self._stall_aperture(j)
                he = max(h, stall) if stall is not None else h
                for m, mul, off in [(j, 1.0, 0.0), *self.mimic[j]]:
                    moved_idx.append(self.joint_index[m])
                    moved_q.append(mul * he + off)
                    moved_v.append(0.0)
                    moved_f.append(self.effort[m])
                    moved_g.append(FINGER_GAIN)
        if moved_idx:
            p.setJointMotorControlArray(self.robot, moved_idx, p.POSITION_CONTROL, targetPositions=moved_q,
                                        targetVelocities=moved_v, forces=moved_f,
                                        positionGains=moved_g,
                                        velocityGains=[1.0] * len(moved_idx))

    # ---------------------------------------------------------- interfaces
    def read_joints(self, names: Sequence[str]) -> JointState:
        try:
            idx = [self.joint_index[n] for n in names]
        except KeyError as e:
            raise CommandError(f"unknown joint {e}; the model has {len(self.joint_index)} joints") from None
        st = self.p.getJointStates(self.robot, idx)
        q = np.array([s[0] + self.bias.get(n, 0.0) for s, n in zip(st, names, strict=True)])
        return JointState(tuple(names), q, np.array([s[1] for s in st]), self.clock.now())

    def _check_movable(self, name: str) -> None:
        if name in self.frozen:
            raise CommandError(f"joint '{name}' is held rigid in this simulation (the profile's model.sim_frozen)")

    def command_velocities(self, names: Sequence[str], velocities: np.ndarray) -> None:
        for n, v in zip(names, velocities, strict=True):
            if n not in self.joint_index:
                raise CommandError(f"unknown joint '{n}'")
            self._check_movable(n)
            if float(v) == 0.0 and self.v_cmd.get(n, 0.0) != 0.0:
                # hold where the joint is now, so stopping takes effect at once
                q = self.p.getJointState(self.robot, self.joint_index[n])[0]
                self.q_target[n] = q
                self.p.setJointMotorControl2(self.robot, self.joint_index[n], self.p.POSITION_CONTROL,
                                             targetPosition=q, targetVelocity=0.0, force=self.effort[n],
                                             positionGain=POSITION_GAIN)
            elif float(v) != 0.0 and self.v_cmd.get(n, 0.0) == 0.0:
                # starts moving: its servo target starts where the joint is
                self.q_target[n] = self.p.getJointState(self.robot, self.joint_index[n])[0]
            self.v_cmd[n] = float(v)

    def command_positions(self, names: Sequence[str], targets: np.ndarray, speeds: np.ndarray) -> None:
        p = self.p
        for n, q, s in zip(names, targets, speeds, strict=True):
            self._check_movable(n)
            q = float(q) - self.bias.get(n, 0.0)  # the joint servo works on the (biased) encoder
            self.v_cmd.pop(n, None)
            self.q_target[n] = float(q)
            p.setJointMotorControl2(self.robot, self.joint_index[n], p.POSITION_CONTROL, targetPosition=float(q),
                                    force=self.effort[n], maxVelocity=float(s), positionGain=POSITION_GAIN)

    def command_hand(self, joint: str, fraction: float, speed: float) -> None:
        self.hand_goal[joint] = float(fraction)
        self.hand_speed[joint] = float(speed)
        if fraction >= GRASP_CLOSE:
            self._release()

    def read_hand(self, joint: str) -> float:
        return float(self.p.getJointState(self.robot, self.joint_index[joint])[0])

    def hand_holding(self, joint: str) -> bool:
        return self.grasp_cid is not None and self._grasp_joint == joint

    def camera_intrinsics(self, camera: str, resolution: str) -> CameraIntrinsics:
        return intrinsics_for(self.profile.cameras[camera], resolution)

    def read_rgbd(self, camera: str, resolution: str) -> RGBDFrame:
        key = f"{camera}/{resolution}"
        cached = self._render_cache.get(key)
        if cached is not None and cached[0] == self.steps:
            return cached[1]
        spec = self.profile.cameras[camera]
        T_base_cam = self.T_base_frame(spec.frame) @ T_frame_optical(spec)
        frame = self.render_frames(camera, resolution, T_base_cam, 1)[0]
        self._render_cache[key] = (self.steps, frame)
        return frame

    def render_frames(self, camera: str, resolution: str, T_base_cam: np.ndarray, count: int,
                      light: dict | None = None) -> list[RGBDFrame]:
        """One render from ``T_base_cam``, delivered as ``count`` frames with independent noise."""
        spec = self.profile.cameras[camera]
        k = intrinsics_for(spec, resolution)
        T_world_cam = self.T_world_base @ T_base_cam
        near, far = RENDER_NEAR_FAR, k.max_range + 0.5
        lk = dict(DEFAULT_LIGHT, **(light or {}))
        self.markers.place(self._T_world_link)
        if self.renderer == "raycast":
            rgb, clean = self._raycaster().render(T_world_cam, k, near, far, lk)
        else:
            proj = projection_matrix(k, near, far, PIXEL_OFFSET[self.renderer])
            img = self.p.getCameraImage(k.width, k.height, view_matrix(T_world_cam), proj,
                                        renderer=self._renderer_flag(), flags=self.pb.ER_NO_SEGMENTATION_MASK,
                                        lightDirection=list(lk["direction"]), lightAmbientCoeff=lk["ambient"],
                                        lightDiffuseCoeff=lk["diffuse"], lightSpecularCoeff=lk["specular"],
                                        shadow=0)
            rgb = np.asarray(img[2], dtype=np.uint8).reshape(k.height, k.width, 4)[:, :, :3].copy()
            clean = zbuffer_to_depth(np.asarray(img[3], dtype=np.float64).reshape(k.height, k.width), near, far)
        frames = []
        for _ in range(count):
            depth = apply_noise(clean, k, spec.noise, self.rng if self.noise else None)
            self._frame_counter += 1
            frames.append(RGBDFrame(rgb, depth, self.clock.now(), self._frame_counter, k, T_base_cam.copy()))
        return frames

    def _renderer_flag(self) -> int:
        """PyBullet's renderer for getCameraImage (the ray-cast path draws its overview with TinyRenderer)."""
        return self.pb.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else self.pb.ER_TINY_RENDERER

    def _raycaster(self) -> RaycastRenderer:
        if self._raycast is None:
            self._raycast = RaycastRenderer(self.p, self.markers.textures)
        return self._raycast

    def set_joint_positions(self, positions: dict[str, float]) -> None:
        """Teleport joints (evaluation scenes only) and hold them there."""
        p = self.p
        for n, q in positions.items():
            if n not in self.joint_index:
                raise CommandError(f"unknown joint '{n}'")
            targets = [(n, float(q))]
            if n in self.hand_state:
                self.hand_state[n] = self.hand_goal[n] = float(q)
                targets += [(m, mul * float(q) + off) for m, mul, off in self.mimic[n]]
            for m, qm in targets:
                i = self.joint_index[m]
                p.resetJointState(self.robot, i, qm)
                self.q_target[m] = qm
                self.v_cmd.pop(m, None)
                p.setJointMotorControl2(self.robot, i, p.POSITION_CONTROL, targetPosition=qm,
                                        force=self.effort[m], positionGain=POSITION_GAIN)
        self._render_cache.clear()

    def render_empty_ms(self, resolution: str) -> float:
        """Benchmark baseline: one render with nothing in view (the renderer's fixed cost)."""
        import time

        spec = next(iter(self.profile.cameras.values()))
        k = intrinsics_for(spec, resolution)
        T = make_T(p=[0.0, 0.0, 50.0])  # far above everything, looking up at the sky
        t0 = time.perf_counter()
        if self.renderer == "raycast":
            self._raycaster().render(T, k, 0.05, 2.5, DEFAULT_LIGHT)
        else:
            self.p.getCameraImage(k.width, k.height, view_matrix(T), projection_matrix(k, 0.05, 2.5),
                                  renderer=self._renderer_flag(), flags=self.pb.ER_NO_SEGMENTATION_MASK)
        return 1000 * (time.perf_counter() - t0)

    def render_overview(self, width: int, height: int) -> np.ndarray:
        """From behind the robot's right shoulder, above, looking at the handle."""
        p = self.p
        g0, g1 = self.world.grip_segment_world()
        target = (g0 + g1) / 2
        base = self.T_world_base[:3, 3]
        back = base - target
        back[2] = 0
        back /= np.linalg.norm(back)
        side = np.cross([0, 0, 1.0], back)
        eye = target + 1.6 * back - 0.9 * side * self.spec.hinge_sign + np.array([0, 0, 0.9])
        view = p.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
        proj = p.computeProjectionMatrixFOV(55, width / height, 0.05, 10)
        img = p.getCameraImage(width, height, view, proj, renderer=self._renderer_flag(),
                               flags=self.pb.ER_NO_SEGMENTATION_MASK, lightDirection=[1.0, -0.6, 2.0])
        return np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def T_base_frame(self, frame: str) -> np.ndarray:
        if frame not in self.link_index:
            raise CommandError(f"unknown frame '{frame}'")
        return inv_T(self.T_world_base) @ self._T_world_link(frame)

    def ground_truth(self) -> GroundTruth:
        return self._gt

    # --------------------------------------------------------------- grasp
    _grasp_joint: str | None = None

    def _stall_aperture(self, joint: str) -> float | None:
        """Aperture at which closing fingers meet the held grip (about its diameter's worth)."""
        if self.grasp_cid is None or self._grasp_joint != joint:
            return None
        d = self.spec.handle.grip_diameter if self.spec.handle.kind == "lever" else 0.02
        return float(np.clip(0.15 + 4.0 * d, 0.15, 0.4))

    def _update_grasp(self) -> None:
        if self.grasp_cid is not None:
            return
        for g in self.profile.grippers.values():
            if self.hand_goal[g.joint] >= GRASP_CLOSE or self.read_hand(g.joint) > 0.6:
                continue
            if self._encloses(g):
                self._grasp(g)
                return

    def _encloses(self, g) -> bool:
        arms = list(self.profile.arms.values())
        arm = next((a for a in arms if a.hand == g.name), arms[0])  # the arm this hand is on
        T_world_tip = self._T_world_link(arm.tip_frame)
        T_tip_world = inv_T(T_world_tip)
        a, b = (T_tip_world[:3, :3] @ x + T_tip_world[:3, 3] for x in self.world.grip_segment_world())
        c = np.asarray(g.grasp_region_center)
        half = np.asarray(g.grasp_region_half_extents)
        ab = b - a
        t = float(np.clip((c - a) @ ab / (ab @ ab), 0.0, 1.0))
        closest = a + t * ab
        if np.any(np.abs(closest - c) > half):
            return False
        cosang = abs(ab @ np.asarray(g.grasp_axis)) / (np.linalg.norm(ab) * np.linalg.norm(g.grasp_axis))
        return cosang >= np.cos(np.radians(g.grasp_max_angle_deg))

    def _grasp(self, g) -> None:
        p = self.p
        hand = self.link_index[g.link]
        # constraint frames are relative to each link's centre of mass, not its URDF frame: using the
        # URDF frame here tied the handle at an offset, and the first step yanked hand and lever together
        st = p.getLinkState(self.robot, hand, computeForwardKinematics=True)
        T_world_hand = pose_to_T(st[0], st[1])
        hst = p.getLinkState(self.world.door, self.world.HANDLE, computeForwardKinematics=True)
        T_world_hl = pose_to_T(hst[0], hst[1])
        T_hand_hl = inv_T(T_world_hand) @ T_world_hl
        pos, orn = self._pose(T_hand_hl)
        self.grasp_cid = p.createConstraint(self.robot, hand, self.world.door, self.world.HANDLE,
                                            p.JOINT_FIXED, [0, 0, 0], pos, [0, 0, 0], orn, [0, 0, 0, 1])
        p.changeConstraint(self.grasp_cid, maxForce=GRIP_FORCE)
        self._grasp_joint = g.joint
        # fingers stop on the grip
        self.hand_state[g.joint] = max(self.hand_state[g.joint], self._stall_aperture(g.joint))

    def _release(self) -> None:
        if self.grasp_cid is not None:
            self.p.removeConstraint(self.grasp_cid)
            self.grasp_cid = None
            if self._grasp_joint is not None:
                # the fingers no longer stall on the grip: drive them to where the hand is commanded
                self._hand_refresh.add(self._grasp_joint)
            self._grasp_joint = None


class PyBulletBackend(Backend):
    name = "pybullet"
    description = "PyBullet simulation (headless by default; pybullet?gui=1 for a window)"

    def create(self, uri: BackendURI, options: BackendOptions) -> Hardware:
        return PyBulletHardware(uri, options)
