"""Joint velocity over NAOqi, which has none: a target moving just ahead of the commanded integral.

Each moving joint keeps a reference, the integral of its commanded velocity
over wall time. Each refresh sends one ``setAngles`` for all of them: targets
``lead`` seconds of motion ahead of their references, at a speed fraction a
little above the fastest joint's share of its limit, so that every joint can
make up a refresh that came late. Every target stays within ``|v| horizon`` of
the joint's measured angle: a joint that is blocked cannot wind up a lead, and
a client that stops refreshing (hung, killed, unplugged) leaves each joint at
most ``|v| horizon`` to go, after which it stops. The 2017 code aimed each
joint at its limit at ``|v| / v_max``, which sent a lost client's arm there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

CATCH_UP = 1.5  # the speed fraction over the fastest joint's: room to make up a late refresh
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

    def setpoints(self) -> tuple[list[str], list[float], float] | None:
        """The ``setAngles`` that keeps every moving joint going (and stops the ones just stopped)."""
        if not self.moving:
            return None
        names = [*self.held, *sorted(self._stopping)]
        targets = []
        for n in names:
            v = self.held.get(n, 0.0)
            lo, hi = self._band(n, v)
            targets.append(min(hi, max(lo, self.ref[n] + v * self.lead)))
        share = max((abs(v) / self.vmax[n] for n, v in self.held.items()), default=0.0)
        fraction = min(1.0, max(MIN_FRACTION, CATCH_UP * share)) if self.held else 1.0
        for n in self._stopping:  # held at their reference from now on: nothing more to send
            del self.ref[n]
        self._stopping.clear()
        return names, targets, fraction
