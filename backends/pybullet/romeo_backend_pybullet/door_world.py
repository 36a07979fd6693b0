"""Builds a DoorSpec in PyBullet and runs its latch and handle spring.

Bodies: a static floor, a static wall with a frame around the opening, and one
door multibody (static base on the hinge axis, link 0 the panel on a revolute
hinge, link 1 the handle on a revolute joint about the door normal). World
frame = the door frame D of ``romeo_sdk.world.door_spec``.

Latch rule (checked every physics step): while engaged, the hinge motor holds
the door with ``latch.holding_torque``; it releases once the handle is turned
to ``unlock_angle``, and engages again when the door is back within
``LATCH_ZONE`` of closed with the handle below the unlock angle (the bolt snaps
into the strike plate). A ``locked`` latch never releases. The handle's return spring is a torque
``-(preload + k*angle) - c*rate``, its rest stop the joint's lower limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from romeo_sdk.geometry import R_to_quat, make_T, pose_to_T
from romeo_sdk.world.door_spec import DoorSpec

LATCH_ZONE = 0.01  # rad
HANDLE_DAMPING = 0.02  # N m s / rad
WOOD = [0.55, 0.36, 0.2, 1.0]
WALL = [0.86, 0.84, 0.78, 1.0]
FRAME = [0.95, 0.95, 0.93, 1.0]
METAL = [0.72, 0.72, 0.75, 1.0]
FLOOR = [0.5, 0.5, 0.52, 1.0]


@dataclass
class HandleGeometry:
    """The grip as a segment in the handle frame (x along the lever, z out of the door)."""

    grip_start: np.ndarray
    grip_end: np.ndarray
    R_link_handle: np.ndarray  # handle frame in the handle link frame


def visual_mesh(p, mesh: dict, mesh_files: bool, **kw) -> int:
    """A visual shape from inline vertex arrays, or from the same mesh as an OBJ file where
    the renderer reads files only (the EGL plugin, the ray caster)."""
    if not mesh_files:
        return p.createVisualShape(p.GEOM_MESH, **mesh, **kw)
    from romeo_backend_pybullet.render_assets import mesh_obj

    return p.createVisualShape(p.GEOM_MESH, fileName=str(mesh_obj(**mesh)), **kw)


def _box(p, half, pos, rgba, faces=("+x",), mesh_files: bool = False):
    """A static box: full collision box, but only the listed faces are drawn.

    TinyRenderer's cost grows with each triangle's screen footprint, and the
    robot never sees the back of a wall, so drawing only the faces that can
    face it cut a QVGA frame from ~25 ms to a few ms.
    """
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
    vis = visual_mesh(p, _faces_mesh(half, faces), mesh_files, rgbaColor=rgba)
    return p.createMultiBody(0, col, vis, pos)


def _faces_mesh(half, faces, offset=(0.0, 0.0, 0.0), cell: float = 0.5) -> dict:
    """Vertices, indices and normals of some faces of a box centred at ``offset``.

    Faces are split into cells of about ``cell`` metres: TinyRenderer scans each
    triangle's bounding box, so a wall-sized triangle costs a whole-screen scan.
    """
    verts, idx, normals = [], [], []
    hx, hy, hz = half
    o = np.asarray(offset, float)
    for f in faces:
        axis = "xyz".index(f[1])
        sign = 1.0 if f[0] == "+" else -1.0
        n = np.zeros(3)
        n[axis] = sign
        u = np.zeros(3)
        v = np.zeros(3)
        a1, a2 = [a for a in range(3) if a != axis]
        u[a1], v[a2] = (hx, hy, hz)[a1], (hx, hy, hz)[a2]
        if np.dot(np.cross(u, v), n) < 0:
            u, v = v, u
        c = o + n * (hx, hy, hz)[axis]
        nu = max(1, int(np.ceil(2 * np.linalg.norm(u) / cell)))
        nv = max(1, int(np.ceil(2 * np.linalg.norm(v) / cell)))
        base = len(verts)
        for j in range(nv + 1):
            for i in range(nu + 1):
                verts.append(c + u * (2 * i / nu - 1) + v * (2 * j / nv - 1))
                normals.append(n)
        for j in range(nv):
            for i in range(nu):
                a = base + j * (nu + 1) + i
                idx += [a, a + 1, a + nu + 2, a, a + nu + 2, a + nu + 1]
    return {"vertices": [list(map(float, x)) for x in verts], "indices": idx,
            "normals": [list(map(float, x)) for x in normals]}


def _R_x_to(v: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto unit vector ``v`` (for cylinders along ``v``)."""
    z = v / np.linalg.norm(v)
    a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


class DoorWorld:
    def __init__(self, p, spec: DoorSpec, mesh_files: bool = False) -> None:
        self.p = p
        self.spec = spec
        s, e = spec, spec.hinge_sign
        t, w, H = s.thickness, s.width, s.height
        gap = 0.004
        # floor
        box = partial(_box, mesh_files=mesh_files)
        self.floor = box(p, [4, 4, 0.05], [0, 0, -0.05], FLOOR, faces=("+z",))
        # wall with an opening of y in [y0, y1] (D frame), behind the door face x=0
        y0, y1 = sorted([0.0, e * w])
        y0, y1 = y0 - gap, y1 + gap
        wt = s.wall_thickness
        wx = -wt / 2
        span = 3.0
        self.walls = [
            box(p, [wt / 2, span / 2, 1.3], [wx, y0 - span / 2, 1.3], WALL),
            box(p, [wt / 2, span / 2, 1.3], [wx, y1 + span / 2, 1.3], WALL),
            box(p, [wt / 2, (y1 - y0) / 2, (2.6 - H) / 2], [wx, (y0 + y1) / 2, (2.6 + H) / 2], WALL),
        ]
        # casing: protrudes 1.5 cm from the wall around the opening
        fw, fd = s.frame_width, 0.015
        self.walls += [
            box(p, [fd / 2, fw / 2, H / 2], [fd / 2, y0 - fw / 2, H / 2], FRAME, ("+x", "+y")),
            box(p, [fd / 2, fw / 2, H / 2], [fd / 2, y1 + fw / 2, H / 2], FRAME, ("+x", "-y")),
            box(p, [fd / 2, (y1 - y0) / 2 + fw, fw / 2], [fd / 2, (y0 + y1) / 2, H + fw / 2], FRAME,
                 ("+x", "-z")),
        ]
        # door multibody
        hinge_x = 0.0 if s.opening == "pull" else -t
        hinge_axis = [0, 0, -e if s.opening == "pull" else e]
        panel_half = [t / 2, w / 2 - gap, (H - 0.01) / 2]
        panel_pos = [-t / 2 - hinge_x, e * w / 2, 0.005 + panel_half[2]]
        panel_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=panel_half, collisionFramePosition=panel_pos)
        # the back face is hidden from the robot side; edges show once the door swings
        panel_vis = visual_mesh(p, _faces_mesh(panel_half, ("+x", "+y", "-y", "+z", "-z"), offset=panel_pos),
                                mesh_files, rgbaColor=WOOD)
        axis_D = spec.handle_axis_point_D()
        handle_rel = [axis_D[0] - hinge_x, axis_D[1], axis_D[2]]
        h = s.handle
        handle_axis = [e if h.turn == "down" else -e, 0, 0]
        # handle frame in the handle link frame: x = lever dir (-e y), z = door normal (+x)
        R_lh = np.column_stack([[0, -e, 0], [0, 0, -e], [1, 0, 0]]).astype(float)
        h_col, h_vis, self.handle_geom = self._handle_shapes(R_lh)
        self.door = p.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
            basePosition=[hinge_x, 0, 0],
            linkMasses=[s.mass, h.mass],
            linkCollisionShapeIndices=[panel_col, h_col],
            linkVisualShapeIndices=[panel_vis, h_vis],
            linkPositions=[[0, 0, 0], handle_rel],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, 0], [0, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 1],
            linkJointTypes=[p.JOINT_REVOLUTE, p.JOINT_REVOLUTE],
            linkJointAxis=[hinge_axis, handle_axis],
        )
        self.HINGE, self.HANDLE = 0, 1
        # inertia about the hinge: a slab rotating about its edge
        p.changeDynamics(self.door, self.HINGE, localInertiaDiagonal=[
            s.mass * (w * w + H * H) / 12, s.mass * (t * t + H * H) / 12, s.mass * w * w / 3],
            jointLowerLimit=0.0, jointUpperLimit=s.max_open, jointDamping=s.hinge_damping,
            lateralFriction=0.8)
        p.changeDynamics(self.door, self.HANDLE, jointLowerLimit=0.0,
                         jointUpperLimit=s.latch.handle_max_angle, lateralFriction=1.0,
                         localInertiaDiagonal=[2e-4, 2e-4, 2e-4])
        # the handle is spring-driven: no default velocity motor on it
        p.setJointMotorControl2(self.door, self.HANDLE, p.VELOCITY_CONTROL, targetVelocity=0, force=0)
        self.latched = True
        self._apply_latch()

    def _handle_shapes(self, R_lh):
        """Collision and visual shapes of the handle link, plus its grip segment."""
        p, h = self.p, self.spec.handle
        x_l = R_lh[:, 0]  # lever direction in link coords
        n_l = R_lh[:, 2]  # door normal in link coords
        if h.kind == "none":
            # no body at all; the lever's segment stays defined so placement still works
            L, so = h.lever_length, h.standoff
            return -1, -1, HandleGeometry(np.array([0.3 * L, 0, so]), np.array([L, 0, so]), R_lh)
        if h.kind == "lever":
            r = h.grip_diameter / 2
            L, so = h.lever_length, h.standoff
            shaft_r = max(0.008, r * 0.8)
            parts = [  # (shape, radius, length, centre, direction)
                ("cyl", h.rose_diameter / 2, 0.012, n_l * 0.006, n_l),
                ("cyl", shaft_r, so, n_l * so / 2, n_l),
                ("cyl", r, L + r, x_l * (L - r) / 2 + n_l * so, x_l),
            ]
            kw = dict(shapeTypes=[], radii=[], lengths=[], collisionFramePositions=[],
                      collisionFrameOrientations=[])
            vkw = dict(shapeTypes=[], radii=[], lengths=[], visualFramePositions=[],
                       visualFrameOrientations=[], rgbaColors=[])
            for _, rad, ln, c, d in parts:
                q = R_to_quat(_R_x_to(np.asarray(d, float))).tolist()
                kw["shapeTypes"].append(p.GEOM_CYLINDER)
                kw["radii"].append(rad)
                kw["lengths"].append(ln)
                kw["collisionFramePositions"].append(list(c))
                kw["collisionFrameOrientations"].append(q)
                vkw["shapeTypes"].append(p.GEOM_CYLINDER)
                vkw["radii"].append(rad)
                vkw["lengths"].append(ln)
                vkw["visualFramePositions"].append(list(c))
                vkw["visualFrameOrientations"].append(q)
                vkw["rgbaColors"].append(METAL)
            col = p.createCollisionShapeArray(**kw)
            vis = p.createVisualShapeArray(**vkw)
            geom = HandleGeometry(np.array([0.3 * L, 0, so]), np.array([L, 0, so]), R_lh)
            return col, vis, geom
        # mesh handle: mesh axis -> door normal, mesh lever dir -> lever dir
        a = np.asarray(h.mesh_axis, float)
        a /= np.linalg.norm(a)
        ld = np.asarray(h.mesh_lever_dir, float)
        ld = ld - a * (ld @ a)
        ld /= np.linalg.norm(ld)
        R_mesh = np.column_stack([ld, np.cross(a, ld), a])  # handle frame axes in mesh coords
        R_link_mesh = R_lh @ R_mesh.T
        q = R_to_quat(R_link_mesh).tolist()
        files = [str(f) for f in h.mesh_paths()]
        scale = [h.mesh_scale] * 3
        col = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_MESH] * len(files), fileNames=files, meshScales=[scale] * len(files),
            collisionFramePositions=[[0, 0, 0]] * len(files), collisionFrameOrientations=[q] * len(files))
        vis = p.createVisualShapeArray(
            shapeTypes=[p.GEOM_MESH] * len(files), fileNames=files, meshScales=[scale] * len(files),
            visualFramePositions=[[0, 0, 0]] * len(files), visualFrameOrientations=[q] * len(files),
            rgbaColors=[METAL] * len(files))
        # grip segment from the vertices: the part of the lever beyond 40% of its reach
        pts = np.concatenate([_stl_vertices(f) for f in files]) * h.mesh_scale
        ph = pts @ R_mesh  # in handle-frame coordinates
        reach = ph[:, 0].max()
        far = ph[ph[:, 0] > 0.4 * reach]
        so = float(np.median(far[:, 2]))
        geom = HandleGeometry(np.array([0.3 * reach, 0, so]), np.array([reach, 0, so]), R_lh)
        return col, vis, geom

    # ------------------------------------------------------------ per step
    def step(self) -> None:
        """Latch and handle spring, once per physics step (before stepSimulation)."""
        p, s = self.p, self.spec
        (hinge, _, _, _), (handle, handle_rate, _, _) = p.getJointStates(self.door, [self.HINGE, self.HANDLE])
        unlocked = handle >= s.latch.unlock_angle and not s.latch.locked
        if self.latched and unlocked:
            self.latched = False
            self._apply_latch()
        elif not self.latched and hinge < LATCH_ZONE and not unlocked:
            self.latched = True
            self._apply_latch()
        tau = -(s.latch.spring_preload + s.latch.spring_stiffness * handle) - HANDLE_DAMPING * handle_rate
        p.setJointMotorControl2(self.door, self.HANDLE, p.TORQUE_CONTROL, force=tau)

    def _apply_latch(self) -> None:
        force = self.spec.latch.holding_torque if self.latched else self.spec.hinge_friction
        self.p.setJointMotorControl2(self.door, self.HINGE, self.p.VELOCITY_CONTROL,
                                     targetVelocity=0, force=force)

    # ----------------------------------------------------------- queries
    def hinge_angle(self) -> float:
        return float(self.p.getJointState(self.door, self.HINGE)[0])

    def handle_angle(self) -> float:
        return float(self.p.getJointState(self.door, self.HANDLE)[0])

    def swing_clearance(self, body: int, angle: float, reach: float = 0.5) -> float:
        """Least distance (m) from ``body`` to the panel swung to ``angle``; ``reach`` if farther.

        The hinge is set there for the query only and put back, speed included.
        """
        p = self.p
        q, qd = p.getJointState(self.door, self.HINGE)[:2]
        p.resetJointState(self.door, self.HINGE, float(angle))
        try:
            points = p.getClosestPoints(bodyA=body, bodyB=self.door, distance=reach, linkIndexB=self.HINGE)
        finally:
            p.resetJointState(self.door, self.HINGE, q, qd)
        return float(min((c[8] for c in points), default=reach))

    def T_world_handle_link(self) -> np.ndarray:
        st = self.p.getLinkState(self.door, self.HANDLE, computeForwardKinematics=True)
        return pose_to_T(st[4], st[5])

    def T_world_handle(self) -> np.ndarray:
        return self.T_world_handle_link() @ make_T(self.handle_geom.R_link_handle)

    def grip_segment_world(self) -> tuple[np.ndarray, np.ndarray]:
        T = self.T_world_handle()
        g = self.handle_geom
        return (T[:3, :3] @ g.grip_start + T[:3, 3], T[:3, :3] @ g.grip_end + T[:3, 3])


def _stl_vertices(path: str) -> np.ndarray:
    """Vertices of an STL file (binary or ASCII), via open3d."""
    import open3d as o3d

    mesh = o3d.io.read_triangle_mesh(path)
    v = np.asarray(mesh.vertices)
    if v.size == 0:
        raise ValueError(f"{path}: no vertices (not an STL file?)")
    return v
