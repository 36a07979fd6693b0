"""The safety layer's rules, as pure functions plus a watchdog.

It sits between every part and every backend (see ``romeo_sdk.parts``). It
rejects non-finite commands, clamps velocities to the profile's limits and
scales them so that no joint can cross its position limit (with a margin)
within one control tick, and zeroes velocities when commands stop arriving.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from romeo_sdk.errors import CommandError
from romeo_sdk.interfaces.joints import JointLimits


def to_vector(
    command: Sequence[float] | np.ndarray | Mapping[str, float], names: tuple[str, ...], what: str
) -> np.ndarray:
    """One finite float per joint of ``names``, or a ``CommandError`` saying what is wrong."""
    if isinstance(command, Mapping):
        unknown = [k for k in command if k not in names]
        if unknown:
            raise CommandError(
                f"{what}: unknown joint(s) {', '.join(map(str, unknown))}; this part has "
                f"{', '.join(names)}"
            )
        vec = np.zeros(len(names))
        for i, n in enumerate(names):
            if n in command:
                vec[i] = _as_float(command[n], what, n)
    else:
        try:
            vec = np.asarray(command, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise CommandError(f"{what}: expected {len(names)} numbers, got {command!r}") from None
        if vec.shape != (len(names),):
            raise CommandError(
                f"{what}: expected {len(names)} values ({', '.join(names)}), got {vec.size}"
            )
    bad = [names[i] for i in np.flatnonzero(~np.isfinite(vec))]
    if bad:
        raise CommandError(f"{what}: non-finite value for {', '.join(bad)}; the part was stopped")
    return vec


def _as_float(v: object, what: str, joint: str) -> float:
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise CommandError(f"{what}: value for {joint} is not a number: {v!r}") from None


APPROACH_TICKS = 3.0


def limit_velocity(
    v: np.ndarray, q: np.ndarray, limits: JointLimits, dt: float
) -> np.ndarray:
    """Clamp to the velocity limits, then slow down near the position limits.

    Toward a limit the speed is at most ``distance / (APPROACH_TICKS * dt)``: the
    joint closes in exponentially, so it arrives slowly and a real motor's lag
    cannot carry it past. A joint already outside its (margined) range may only
    move back inside.
    """
    # minimum/maximum rather than clip: the same bounds, without clip's per-call overhead (every tick)
    v = np.maximum(np.minimum(v, limits.velocity), -limits.velocity)
    horizon = APPROACH_TICKS * dt
    v_max_up = np.maximum((limits.upper - q) / horizon, 0.0)
    v_max_down = np.minimum((limits.lower - q) / horizon, 0.0)
    return np.minimum(np.maximum(v, v_max_down), v_max_up)


def clamp_positions(q: np.ndarray, limits: JointLimits) -> np.ndarray:
    return np.clip(q, limits.lower, limits.upper)


class Watchdog:
    """Trips when no command arrived for ``timeout`` seconds of backend time."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.last_command: float | None = None

    def feed(self, now: float) -> None:
        self.last_command = now

    def disarm(self) -> None:
        self.last_command = None

    def expired(self, now: float) -> bool:
        return self.last_command is not None and now - self.last_command > self.timeout + 1e-9
