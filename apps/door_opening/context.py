"""What the door app's phases and skills share: the robot's parts, and what the episode has learnt so far.

Each field says who writes it. Phases read what they need and write only what
their own step establishes (the door they perceived, the grasp they planned,
how far the lever turned); the skills they call write the measurements they
take (the door's angle, the hinge distance) and the hand's shape.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from romeo_sdk.control.ik import KinematicIK
from romeo_sdk.control.motion import ArmLoop
from romeo_sdk.parts.arm import SafeArm
from romeo_sdk.parts.camera import Camera
from romeo_sdk.parts.clock import SupervisedClock
from romeo_sdk.parts.gripper import SafeGripper
from romeo_sdk.parts.head import SafeHead
from romeo_sdk.perception import HandleLocalizer
from romeo_sdk.profiles.profile import GripperSpec
from romeo_sdk.robot import Robot

from .config import DoorAppConfig
from .geometry import DoorGeometry

PhaseHook = Callable[[str, str, str], None]  # (phase, event start|ok|failed|retry|note, detail)


@dataclass
class ArmInUse:
    """The arm and hand the episode uses. Written by ``skills.arms.use_arm`` only."""

    name: str
    chain: SafeArm
    hand_name: str
    hand: SafeGripper
    grip_spec: GripperSpec
    # the configuration's hand yaws are the profile's reference hand's: on its mirror image the
    # same grasp, mirrored, has the yaw negated (the profile's ``mirror_sign``)
    yaw_sign: float
    loop: ArmLoop | None = None  # made on first use (``context.loop``)


@dataclass
class Grasp:
    """Where and how the hand takes the grip. The arm's defaults (``use_arm``), then the plan's choice."""

    fraction: float  # along the lever, axis -> free end
    center: np.ndarray  # the grip's place in the hand's grasp region (tip frame)
    tilt: float  # rad, fingers down from "into the door", about the grip
    yaw: float  # rad, about the palm normal


@dataclass
class DoorContext:
    # ---- the robot and what the app works with (set once, at the start)
    robot: Robot
    cfg: DoorAppConfig
    clock: SupervisedClock
    camera: Camera
    head: SafeHead | None
    localizer: HandleLocalizer
    ik: KinematicIK  # the app's kinematic model for planning (and its bounds, see skills.panel)
    arm: ArmInUse
    grasp: Grasp
    on_phase: PhaseHook | None = None
    on_tick: Callable[[str], None] | None = None  # every control tick, with the phase (tests inject faults)
    # ---- where the episode is: the machine
    phase: str = ""
    # ---- the door as perceived, shut (localize, refined by pbvs): what the panel, the ways clear of it
    # and the swings are measured from. ``open_handle``: the handle where the pull left it (close_approach)
    door: DoorGeometry | None = None
    open_handle: DoorGeometry | None = None
    # ---- the door as measured (skills.sense, the swing): its angle, and the hinge's distance
    door_angle: float | None = None
    hinge_radius: float = 0.75
    # ---- the plan (skills.plan): the arm's way through the task, and the lever turn it reaches
    q_plan: list[dict[str, float]] = field(default_factory=list)
    turn_plan: float = 0.0
    # ---- the lever (unlatch; skills.held): how far it was turned, and let back after the latch
    turned: float = 0.0
    unturned_by: float = 0.0
    # ---- the hold (grasp): the hand's pose on the grip, the first time on the closed door
    T_grasp: np.ndarray | None = None
    T_grasp_closed: np.ndarray | None = None
    # ---- the hand's shape (skills.hand): a fist is checked by its box, and kept off the grip
    fist: bool = False
    off_grip: bool = False
    # ---- closing by pressing (skills.press): the fist's orientation, panel point and reach past the
    # tip, and the IK's way along the press; None while the close holds the handle
    press: tuple[np.ndarray, np.ndarray, float] | None = None
    q_press: list[dict[str, float]] = field(default_factory=list)

    @property
    def handle(self) -> DoorGeometry | None:
        """The handle the hand works on: on the open door once the close has placed it, else the shut door's."""
        return self.open_handle if self.open_handle is not None else self.door

    @property
    def closing(self) -> bool:
        return self.open_handle is not None


# ---------------------------------------------------------------- small shared helpers
def tick(ctx: DoorContext) -> None:
    """Called wherever a control tick went by: the tests' fault injection hook."""
    if ctx.on_tick is not None:
        ctx.on_tick(ctx.phase)


def event(ctx: DoorContext, phase: str, what: str, detail: str) -> None:
    """A phase event: to the robot's event sink (a recording) and the caller's hook (a progress bar)."""
    ctx.robot.events.log_event(f"phase {phase} {what}{': ' + detail if detail else ''}", ctx.clock.now(),
                               level="WARNING" if what in ("failed", "retry") else "INFO", name="door_app")
    if ctx.on_phase is not None:
        ctx.on_phase(phase, what, detail)


def loop(ctx: DoorContext) -> ArmLoop:
    """The arm's control loop (the whole-body QP on it), made on first use."""
    if ctx.arm.loop is None:
        ctx.arm.loop = ArmLoop(ctx.robot, arm=ctx.arm.name)
    return ctx.arm.loop


def arm_q(ctx: DoorContext) -> dict[str, float]:
    st = ctx.arm.chain.state()
    return dict(zip(st.names, st.position, strict=True))


def head_q(ctx: DoorContext) -> dict[str, float]:
    if ctx.head is None:
        return {}
    hs = ctx.head.state()
    return dict(zip(hs.names, hs.position, strict=True))
