"""Joint velocity over NAOqi, which has none: for each moving joint, a target just ahead, at its own speed.

Each joint ``j`` commanded ``v`` gets ``setAngles(j, ref + v lead, |v| / v_max)``:
NAOqi moves a joint toward its target at the speed fraction given, so the
joint runs at exactly ``|v|`` until it gets there, ``lead`` seconds later. The
reference ``ref`` is the integral of the commanded velocity, over the time the
app was there to refresh it: each refresh moves it on by what elapsed since the
last, but by ``lead`` at most. So an app that keeps its control period moves
the arm continuously at ``v``, and an app that computed for longer than
``lead`` between two ticks finds the arm waiting where it said, not run on:
each tick of the app moves the arm by about one tick of motion, as in the
lock-step simulation it was tuned in, whatever the tick took. One call per
joint, each with its own fraction: one fraction shared by all would move each
joint at its own share of it, off the commanded direction, and through a held
handle the arm would fight itself.

A client that stops refreshing (hung, killed, unplugged) leaves each joint at
most ``|v| lead`` to go. Every target also stays within ``|v| horizon`` of the
joint's measured angle, so a blocked joint cannot wind up a lead. The 2017
code aimed each joint at its limit instead, where a lost client's arm went.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

MIN_FRACTION = 1e-3  # setAngles takes a fraction in (0, 1]
MIN_BAND = 0.002  # rad a target may stray from the measured angle, at the least


class VelocityEmulator:
    def __init__(self, vmax: Mapping[str, float], horizon: float, lead: float) -> None:
        self.vmax = dict(vmax)
        self.horizon, self.lead = horizon, min(lead, horizon)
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
        """Integrate the held velocities up to ``now``: what elapsed since the last call, ``lead`` at most
        (the joints ran that far and waited)."""
        dt = 0.0 if self._t is None else min(self.lead, max(0.0, now - self._t))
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
            out.append((n, min(hi, max(lo, self.ref[n] + v * self.lead)),
                        min(1.0, max(MIN_FRACTION, abs(v) / self.vmax[n]))))
        for n in sorted(self._stopping):  # held at their reference from now on: nothing more to send
            out.append((n, self.ref.pop(n), 1.0))
        self._stopping.clear()
        return out
