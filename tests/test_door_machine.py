"""The door app's machine and single phases, against a fake context: no simulator, milliseconds each.

The end-to-end tests (test_door_app.py) pin whole episodes; these pin the
transition table's rules (retry edges, shared budgets, abort on anything
else) and what a phase decides from what its sensors say.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import SimpleNamespace

import numpy as np
import pytest

from apps.door_opening.config import DoorAppConfig
from apps.door_opening.episode import EpisodeResult, PhaseError
from apps.door_opening.graph import CLOSE, OPEN, _lever_turned_short
from apps.door_opening.machine import END, Graph, Machine, Outcome, Phase, Retry
from apps.door_opening.phases import PHASES
from apps.door_opening.phases.localize import Localize
from romeo_sdk.errors import RomeoError
from romeo_sdk.events import NullEventSink
from romeo_sdk.geometry import make_T
from romeo_sdk.perception.estimate import Status

CFG = DoorAppConfig.for_robot("romeo")


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


class Events(NullEventSink):
    def __init__(self) -> None:
        self.lines: list[str] = []

    def log_event(self, text: str, stamp: float, level: str = "INFO", name: str = "romeo") -> None:
        self.lines.append(text)


def fake_ctx(**kw) -> SimpleNamespace:
    ctx = SimpleNamespace(robot=SimpleNamespace(events=Events()), cfg=CFG, clock=FakeClock(), phase="",
                          on_phase=None, on_tick=None, turned=0.0, turn_plan=CFG.turn.angle)
    for k, v in kw.items():
        setattr(ctx, k, v)
    return ctx


class Scripted(Phase):
    """A phase that fails as told, one entry per run (``None``: succeeds)."""

    def __init__(self, name: str, script: list[BaseException | None], log: list[str]) -> None:
        self.name, self.script, self.log = name, list(script), log

    def execute(self, ctx) -> Outcome:
        self.log.append(self.name)
        ctx.clock.sleep(0.5)
        err = self.script.pop(0) if self.script else None
        if err is not None:
            raise err
        return Outcome(f"{self.name} done")


def _no_hands(graph: Graph) -> Graph:
    """The graph with its edges' let-go (which moves the hand) replaced by a note in the context."""
    def note(ctx) -> None:
        ctx.let_go = getattr(ctx, "let_go", 0) + 1
    return replace(graph, retry={k: replace(e, before=note if e.before else None) for k, e in graph.retry.items()})


def _machine(graph: Graph, scripts: dict[str, list], ctx=None) -> tuple[Machine, list[str], EpisodeResult]:
    log: list[str] = []
    phases = {n: Scripted(n, scripts.get(n, []), log) for n in graph.next}
    result = EpisodeResult(success=False, door_angle_rad=None)
    return Machine(ctx or fake_ctx(), phases, result), log, result


def test_the_graphs_name_a_phase_for_every_state_and_lead_to_the_end():
    for g in (OPEN, CLOSE):
        names = g.phases()
        assert names[0] == g.start and set(names) == set(g.next) and g.next[names[-1]] == END
        for name in names:
            assert PHASES[name].name == name
        for src, edge in g.retry.items():
            assert src in g.next and edge.to in g.next and edge.limit(CFG) >= 1


def test_a_clean_run_goes_along_the_success_path_recording_each_phase():
    m, log, result = _machine(OPEN, {})
    m.run(OPEN)
    assert log == OPEN.phases()
    assert [(p.name, p.outcome) for p in result.phases] == [(n, "ok") for n in OPEN.phases()]
    assert all(p.sim_time_s == pytest.approx(0.5) for p in result.phases)
    assert m.ctx.robot.events.lines[:2] == ["phase look start", "phase look ok: look done"]


def test_a_retryable_grasp_failure_goes_back_along_its_edge_and_lets_go_first():
    let_go = []
    g = Graph("over", {"over": "grasp", "grasp": END},
              {"grasp": Retry("over", "grasp", lambda c: 2, before=lambda ctx: let_go.append(ctx.phase))})
    m, log, result = _machine(g, {"grasp": [PhaseError("missed", retry=True)]})
    m.run(g)
    assert log == ["over", "grasp", "over", "grasp"]
    assert let_go == ["grasp"]
    assert [p.outcome for p in result.phases] == ["ok", "retry", "ok", "ok"]


def test_a_budget_is_shared_by_the_edges_that_name_it_and_then_the_failure_aborts():
    budget = CFG.grasp.retries
    fails = [PhaseError("slipped", retry=True)] * (budget + 1)
    g = _no_hands(OPEN)
    m, log, result = _machine(g, {"grasp": fails[:1], "unlatch": fails[1:]})
    with pytest.raises(PhaseError, match="slipped"):
        m.run(g)
    # the grasp's and the unlatch's retries come from one budget
    assert m.spent == {"grasp": budget} and m.ctx.let_go == budget
    assert result.phases[-1].name == "unlatch" and result.phases[-1].outcome == "failed"
    assert log.count("over") == budget + 1


def test_a_failure_that_is_not_retryable_aborts_at_once():
    m, log, _ = _machine(OPEN, {"grasp": [PhaseError("the hand closed on the door", retry=False)]})
    with pytest.raises(PhaseError):
        m.run(OPEN)
    assert log[-1] == "grasp" and m.spent == {}


def test_a_library_error_becomes_a_phase_failure_never_pushes_on():
    m, log, result = _machine(OPEN, {"approach": [RomeoError("connection lost")]})
    with pytest.raises(PhaseError, match="RomeoError: connection lost"):
        m.run(OPEN)
    assert log[-1] == "approach" and result.phases[-1].outcome == "failed"


def test_a_latched_pull_turns_again_only_where_the_lever_turned_short():
    ctx = fake_ctx(turned=CFG.turn.angle)  # turned all the way: a door that does not move is locked
    assert not _lever_turned_short(ctx)
    m, log, _ = _machine(OPEN, {"pull": [PhaseError("latched", retry=True)]}, ctx)
    with pytest.raises(PhaseError, match="latched"):
        m.run(OPEN)
    ctx = fake_ctx(turned=0.5 * CFG.turn.angle)
    m, log, _ = _machine(OPEN, {"pull": [PhaseError("latched", retry=True)]}, ctx)
    m.run(OPEN)
    assert log[log.index("pull") + 1] == "unlatch" and m.spent == {"turn": 1}


# ---------------------------------------------------------------- a phase alone: localize
@dataclass
class Est:
    ok: bool
    confidence: float = 1.0
    T_camera_handle: np.ndarray = field(default_factory=lambda: np.eye(4))
    length: float = 0.1
    standoff: float = 0.05
    reason: str = ""
    status: Status = Status.OK

    def summary(self, timing: bool = True) -> str:
        return f"handle at {self.T_camera_handle[:3, 3].round(3).tolist()}"


class ScriptedLocalizer:
    def __init__(self, ests: list[Est]) -> None:
        self.ests, self.resets = list(ests), 0

    def reset(self) -> None:
        self.resets += 1

    def localize(self, frame) -> Est:
        return self.ests.pop(0) if self.ests else Est(False, reason="lever length out of range (3.1 cm)",
                                                       status=Status.NO_HANDLE)


def _localize_ctx(ests: list[Est]) -> SimpleNamespace:
    camera = SimpleNamespace(set_resolution=lambda r: None,
                             read=lambda: SimpleNamespace(T_base_camera=make_T(p=[0.0, 0.0, 1.2])))
    arm = SimpleNamespace(name="right_arm")
    return fake_ctx(cfg=CFG.with_overrides({"arm": "right_arm"}), camera=camera, head=None,
                    localizer=ScriptedLocalizer(ests), arm=arm, door=None)


def _at(x: float) -> Est:
    return Est(True, T_camera_handle=make_T(p=[x, 0.1, 0.5]))


def test_localize_takes_the_handle_once_enough_frames_in_a_row_agree():
    n = CFG.localize.frames
    wobble = [_at(0.0), _at(0.5)]  # two far apart: the count starts again
    ctx = _localize_ctx(wobble + [_at(0.3 + 1e-4 * k) for k in range(n)])
    out = Localize().execute(ctx)
    assert "handle at" in out.detail
    assert ctx.door is not None and ctx.door.length == 0.1
    np.testing.assert_allclose(ctx.door.axis_point, [0.3 + 1e-4 * (n - 1), 0.1, 1.7])
    assert ctx.localizer.ests == []  # it stopped at the frame that made the count


def test_localize_with_nothing_usable_fails_with_the_most_frequent_reason():
    weak = [Est(True, confidence=0.0)] * 2  # found, but not trusted
    ctx = _localize_ctx(weak)
    with pytest.raises(PhaseError, match=r"no handle found in \d+ head poses: lever length out of range \(#"):
        Localize().execute(ctx)
    assert ctx.door is None
    assert ctx.localizer.resets == len(CFG.look.pans)  # each head pose starts a fresh track
