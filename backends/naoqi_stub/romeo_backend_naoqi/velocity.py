"""Joint velocity over NAOqi, which has none: for each moving joint, a target a short horizon ahead, at
its own speed.

Each joint ``j`` commanded ``v`` gets ``setAngles(j, ref + v h, |v| / v_max)``,
refreshed every robot cycle: NAOqi moves a joint toward its target at the
speed fraction given, so the joint runs at exactly ``|v|`` while the target
stays ahead of it, and ``ref``, the integral of the commanded velocity over
wall time, keeps the targets on the commanded path. One call per joint, each
with its own fraction: one fraction shared by all moving joints would move
each at its own share of that fraction, off the commanded direction, and
through a held handle the arm would fight itself.

Every target stays within ``|v| h`` of the joint's measured angle: a blocked
joint cannot wind up a lead, and a client that stops refreshing (hung, killed,
unplugged) leaves each joint at most ``|v| h`` to go, after which it stops. The
2017 code aimed each joint at its limit instead, where a lost client's arm went.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

MIN_FRACTION = 1e-3  # setAngles takes a fraction in (0, 1]
MIN_BAND = 0.002  # rad a target may stray from the measured angle, at the least


class VelocityEmulator:
    def __init__(self, vmax: Mapping[str, float], horizon: float) -> None:
        self.vmax = dict(vmax)
        self.horizon = horizon
        self.ref: dict[str, float] = {}
        self.held: dict[str, float] = {}
        self.sensors: dict[str, float] = {}
        self._stopping: set[str] = set()
        self._t: float | None = None

    @property
    def moving(self) -> bool:
        return bool(self.held or self._stopping)

    def _band(self, n: str, v: float) -> tuple[float, float]:
        b = max(abs(v) * self.horizon, MIN_BAND)
        return self.sensors[n] - b, self.sensors[n] + b

    def advance(self, now: float, sensors: Mapping[str, float]) -> None:
        """Integrate the held velocities up to ``now``."""
        dt = 0.0 if self._t is None else max(0.0, now - self._t)
        self._t = now
        self.sensors = dict(sensors)
        for n, v in self.held.items():
            lo, hi = self._band(n, v)
            self.ref[n] = min(hi, max(lo, self.ref[n] + v * dt))

    def command(self, now: float, names: Sequence[str], velocities: Sequence[float],
                sensors: Mapping[str, float]) -> None:
        self.advance(now, sensors)
        for n, v in zip(names, velocities, strict=True):
            v = float(v)
            if v != 0.0:
                self.ref.setdefault(n, sensors[n])
                self.held[n] = v
                self._stopping.discard(n)
            elif n in self.held:
                del self.held[n]
                self._stopping.add(n)

    def setpoints(self) -> list[tuple[str, float, float]]:
        """``(joint, target, fraction)`` for each ``setAngles`` that keeps a moving joint going (or
        stops one just stopped, at its reference, at full speed)."""
        out = []
        for n, v in self.held.items():
            lo, hi = self._band(n, v)
            out.append((n, min(hi, max(lo, self.ref[n] + v * self.horizon)),
                        min(1.0, max(MIN_FRACTION, abs(v) / self.vmax[n]))))
        for n in sorted(self._stopping):  # held at their reference from now on: nothing more to send
            out.append((n, self.ref.pop(n), 1.0))
        self._stopping.clear()
        return out
