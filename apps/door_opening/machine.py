"""The door app's state machine: phases with one closing check each, and a transition table given as data.

A ``Phase`` executes and returns its ``Outcome`` (what it did), or raises
``PhaseError`` (what went wrong, and whether a bounded retry may help). The
``Graph`` says where each outcome leads: on to the next phase, back along a
``Retry`` edge while its budget lasts, or to the abort state, where the arm
stops, lets go and backs off with kinematics only. Budgets are the episode's,
shared by the edges that name them (a grasp retried on the closed door counts
against the close's too).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from romeo_sdk.errors import RomeoError

from .config import DoorAppConfig
from .context import DoorContext, event
from .episode import EpisodeResult, PhaseError, PhaseRecord

END = "end"  # where a graph's last phase leads


@dataclass(frozen=True)
class Outcome:
    """A phase done: what it found or did, for people (the progress line, the episode report)."""

    detail: str = ""


class Phase(ABC):
    """One step of the task, ended by a check from the robot's own sensors."""

    name: str = ""

    @abstractmethod
    def execute(self, ctx: DoorContext) -> Outcome:
        """Do the step; raise ``PhaseError`` where its check fails."""


@dataclass(frozen=True)
class Retry:
    """Where a retryable failure goes: back to ``to``, spending one of ``budget``, if ``when`` holds.

    ``limit`` reads the budget's size from the configuration; ``before`` runs
    first (letting go of a handle that slipped).
    """

    to: str
    budget: str
    limit: Callable[[DoorAppConfig], int]
    when: Callable[[DoorContext], bool] = lambda ctx: True
    before: Callable[[DoorContext], None] | None = None


@dataclass(frozen=True)
class Graph:
    """Phases in order (``next``: where each one's success leads) and the retry edges."""

    start: str
    next: Mapping[str, str]
    retry: Mapping[str, Retry] = field(default_factory=dict)

    def phases(self) -> list[str]:
        """The phases along the success path, in order."""
        out, name = [], self.start
        while name != END:
            out.append(name)
            name = self.next[name]
        return out


class Machine:
    """Runs graphs on one episode's context, recording every phase into ``result``."""

    def __init__(self, ctx: DoorContext, phases: Mapping[str, Phase], result: EpisodeResult,
                 before_phase: Callable[[str], None] | None = None) -> None:
        self.ctx, self.phases, self.result = ctx, phases, result
        self.before_phase = before_phase  # --step: wait for a key press
        self.spent: dict[str, int] = {}  # retry budgets used so far, by name

    def run(self, graph: Graph) -> None:
        """From ``graph.start`` to its end; a failure no retry covers raises ``PhaseError``."""
        name = graph.start
        while name != END:
            back = self._run_phase(name, graph)
            name = back if back is not None else graph.next[name]

    def _run_phase(self, name: str, graph: Graph) -> str | None:
        """Run one phase; a retryable failure returns the phase to go back to."""
        ctx = self.ctx
        if self.before_phase is not None:
            self.before_phase(name)
        ctx.phase = name
        event(ctx, name, "start", "")
        t0, w0 = ctx.clock.now(), time.perf_counter()
        try:
            detail = self.phases[name].execute(ctx).detail
        except PhaseError as e:
            back = self._retry(name, graph, e)
            outcome = "retry" if back else "failed"
            self._record(name, outcome, t0, w0, e.reason)
            if back is None:
                raise
            return back
        except RomeoError as e:  # a library refused (bad command, lost connection): abort, never push on
            self._record(name, "failed", t0, w0, str(e))
            raise PhaseError(f"{type(e).__name__}: {e}") from e
        self._record(name, "ok", t0, w0, detail)
        return None

    def _retry(self, name: str, graph: Graph, e: PhaseError) -> str | None:
        """Where a failed phase may go back to, within its edge's budget; ``None`` aborts."""
        edge = graph.retry.get(name)
        if not e.retry or edge is None:
            return None
        if self.spent.get(edge.budget, 0) >= edge.limit(self.ctx.cfg) or not edge.when(self.ctx):
            return None
        self.spent[edge.budget] = self.spent.get(edge.budget, 0) + 1
        if edge.before is not None:
            edge.before(self.ctx)
        return edge.to

    def _record(self, name: str, outcome: str, t0: float, w0: float, detail: str) -> None:
        ctx = self.ctx
        self.result.phases.append(PhaseRecord(name, outcome, ctx.clock.now() - t0, time.perf_counter() - w0, detail))
        event(ctx, name, outcome, detail)
