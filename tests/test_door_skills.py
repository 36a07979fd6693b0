"""The door app's skills alone, against a fake arm loop: no simulator, milliseconds each."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from apps.door_opening.config import DoorAppConfig
from apps.door_opening.episode import PhaseError
from apps.door_opening.phases.grasp import press_along
from apps.door_opening.skills import moves, ways
from romeo_sdk.geometry import make_T
from tests.test_door_machine import FakeClock

CFG = DoorAppConfig.for_robot("romeo")
DT = 0.01


class WalledLoop:
    """A hand that goes where it is sent along x, except through a wall at ``wall`` m."""

    def __init__(self, clock: FakeClock, wall: float) -> None:
        self.clock, self.wall, self.dt = clock, wall, DT
        self.x = 0.0
        self.wbc = SimpleNamespace(step_pose=self._step)
        self.goal_x = 0.0

    def sync(self) -> np.ndarray:
        return make_T(np.eye(3), [self.x, 0.0, 0.0])

    def _step(self, T_goal: np.ndarray, limit_speed: bool = True) -> SimpleNamespace:
        self.goal_x = float(T_goal[0, 3])
        return SimpleNamespace(ok=True)

    def send(self, res: SimpleNamespace) -> None:
        self.x = min(self.goal_x, self.wall)
        self.clock.t += self.dt


def walled_ctx(wall: float) -> SimpleNamespace:
    clock = FakeClock()
    loop = WalledLoop(clock, wall)
    arm = SimpleNamespace(loop=loop, chain=SimpleNamespace(stop=lambda: None))
    return SimpleNamespace(cfg=CFG, clock=clock, arm=arm, phase="push", on_tick=None)


def path(s: float) -> np.ndarray:
    return make_T(np.eye(3), [0.1 * s, 0.0, 0.0])  # 10 cm over 1 s


def test_a_patient_follow_that_meets_a_wall_stops_with_a_retryable_error():
    ctx = walled_ctx(wall=0.05)
    with pytest.raises(PhaseError, match="behind its path") as e:
        moves.follow(ctx, path, 1.0, lambda: None, patient=True, keep_up=0.02, max_lag=0.04)
    assert e.value.retry
    assert ctx.arm.loop.x == pytest.approx(0.05)  # it pressed against the wall all that time


def test_a_follow_with_a_stop_ends_where_the_hand_falls_behind_in_the_last_part_of_its_path():
    ctx = walled_ctx(wall=0.05)
    s = moves.follow(ctx, path, 1.0, lambda: None, patient=True, keep_up=0.02, max_lag=0.04,
                     stop=(0.4, 0.0005))
    # the wall is met at s = 0.5; the first tick 0.5 mm behind ends the move there, without an error
    assert 0.5 < s < 0.53
    assert ctx.clock.t < 0.6


def test_a_stop_does_not_end_the_move_before_its_share_of_the_path():
    ctx = walled_ctx(wall=0.05)
    with pytest.raises(PhaseError, match="behind its path"):
        moves.follow(ctx, path, 1.0, lambda: None, patient=True, keep_up=0.02, max_lag=0.04, stop=(0.8, 0.0005))


def test_an_unblocked_follow_runs_its_whole_path_whatever_its_stop():
    ctx = walled_ctx(wall=1.0)
    s = moves.follow(ctx, path, 1.0, lambda: None, patient=True, stop=(0.4, 0.0005))
    assert s == pytest.approx(1.0)
    assert ctx.arm.loop.x == pytest.approx(0.1)


# ------------------------------------------------------------------ pressing onto the grip
class GoalsLoop(WalledLoop):
    """A walled loop that also keeps how far ahead of the hand each goal it was asked for lay."""

    def __init__(self, clock: FakeClock, wall: float) -> None:
        super().__init__(clock, wall)
        self.ahead: list[float] = []

    def _step(self, T_goal: np.ndarray, limit_speed: bool = True) -> SimpleNamespace:
        self.ahead.append(float(T_goal[0, 3]) - self.x)
        return super()._step(T_goal, limit_speed)


def press_ctx(wall: float) -> SimpleNamespace:
    ctx = walled_ctx(wall)
    ctx.arm.loop = GoalsLoop(ctx.clock, wall)
    return ctx


def test_a_press_whose_hand_is_stopped_by_the_held_grip_ends_without_asking_past_the_stall():
    gc = CFG.grasp
    ctx = press_ctx(wall=0.002)  # the fingers hold the grip 2 mm into a 6 mm press
    press_along(ctx, make_T(np.eye(3), [0.006, 0.0, 0.0]))
    loop = ctx.arm.loop
    assert loop.x == pytest.approx(0.002)
    # never more than the stall plus a tick of the path ahead of the stuck hand: not the rest of the press
    assert max(loop.ahead) <= gc.press_stall + 0.006 * DT / gc.press_s + 1e-9
    assert ctx.clock.t < 0.75 * gc.press_s  # it ended once stuck, not at the end of the press


def test_a_press_that_nothing_stops_ends_on_its_goal():
    ctx = press_ctx(wall=1.0)
    press_along(ctx, make_T(np.eye(3), [0.006, 0.0, 0.0]))
    assert ctx.arm.loop.x == pytest.approx(0.006)
    assert ctx.clock.t == pytest.approx(CFG.grasp.press_s, abs=2 * DT)


# ------------------------------------------------------------------ backing off the door
def backing_ctx(monkeypatch, clearance: float) -> SimpleNamespace:
    """A hand after a pull whose every back-off line stops short (the wrist at its limits), ``clearance``
    m off the grip; the door and the panel checks are fakes."""
    def blocked(ctx, offsets, what):
        backing.offsets = offsets
        raise PhaseError(f"{what}: the arm would come nearer the open panel")

    monkeypatch.setattr(ways.moves, "straight_off", blocked)
    monkeypatch.setattr(ways.panel, "grip_clearance", lambda ctx, T, door=None: clearance)
    clock = FakeClock()
    events: list[tuple[str, str, str]] = []
    door = SimpleNamespace(normal=np.array([-1.0, 0.0, 0.0]), up=np.array([0.0, 0.0, 1.0]),
                           swing=lambda angle, radius: np.eye(4))
    loop = SimpleNamespace(sync=lambda: make_T(np.eye(3), [0.3, -0.2, 0.1]))
    backing = SimpleNamespace(
        cfg=CFG, clock=clock, door=door, door_angle=0.4, hinge_radius=0.8, off_grip=False, events=events,
        arm=SimpleNamespace(loop=loop), robot=SimpleNamespace(events=SimpleNamespace(log_event=lambda *a, **k: None)),
        on_phase=lambda *e: events.append(e), offsets=None)
    return backing


def test_a_back_off_stopped_short_but_off_the_grip_goes_to_rest_from_there_and_keeps_off_the_grip(monkeypatch):
    ctx = backing_ctx(monkeypatch, clearance=CFG.retract.grip_clear + 0.01)
    ways.back_off(ctx)
    assert ctx.off_grip  # the way to rest is now checked to keep off the grip too
    assert [(p, e) for p, e, d in ctx.events] == [("retract", "note")]
    assert "off the grip" in ctx.events[0][2] and "nearer the open panel" in ctx.events[0][2]
    assert len(ctx.offsets) == 1 + len(CFG.retract.down_lines)  # every line was tried first


def test_a_back_off_stopped_short_still_on_the_grip_is_a_failure(monkeypatch):
    ctx = backing_ctx(monkeypatch, clearance=CFG.retract.grip_clear - 0.01)
    with pytest.raises(PhaseError, match="nearer the open panel"):
        ways.back_off(ctx)
    assert not ctx.off_grip and not ctx.events
