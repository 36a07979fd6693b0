"""What an episode reports: one record per phase, and the outcome."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


class PhaseError(Exception):
    """A phase's closing check failed. ``retry`` says whether a bounded retry may help."""

    def __init__(self, reason: str, retry: bool = False) -> None:
        super().__init__(reason)
        self.reason = reason
        self.retry = retry


@dataclass
class PhaseRecord:
    name: str
    outcome: str  # ok | failed | retry | aborted
    sim_time_s: float
    wall_time_s: float
    detail: str = ""


@dataclass
class EpisodeResult:
    success: bool  # the app's own verdict, from its sensors (an evaluator judges from ground truth)
    door_angle_rad: float | None  # perceived opening angle when the door was released
    phases: list[PhaseRecord] = field(default_factory=list)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    failure_reason: str = ""
    failed_phase: str = ""
    close_success: bool | None = None
    close_angle_rad: float | None = None

    @property
    def ok(self) -> bool:
        """Opened, and closed where a close was asked for."""
        return self.success and self.close_success is not False

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if self.close_success is None:
            d.pop("close_success")
            d.pop("close_angle_rad")
        return d

    def one_line(self) -> str:
        times = " ".join(f"{p.name} {p.sim_time_s:.1f}" for p in self.phases if p.outcome != "retry")
        angle = "-" if self.door_angle_rad is None else f"{self.door_angle_rad:.2f} rad"
        head = "OPENED" if self.success else "FAILED"
        s = f"{head}: door at {angle}; sim {self.sim_time_s:.1f} s, wall {self.wall_time_s:.1f} s [{times}]"
        if self.close_success is not None:
            s += f"; close {'ok' if self.close_success else 'failed'}"
        if self.failure_reason:
            s += f"; {self.failed_phase}: {self.failure_reason}"
        return s
