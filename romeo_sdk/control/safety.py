"""The safety layer's rules, as pure functions plus a watchdog.

It sits between every part and every backend (see ``romeo_sdk.parts``). It
rejects non-finite commands, clamps velocities to the profile's limits and
scales them so that no joint can cross its position limit (with a margin)
within one control tick, and zeroes velocities when commands stop arriving.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence

import numpy as np

from romeo_sdk.errors import CommandError
from romeo_sdk.interfaces.joints import JointLimits


def real_number(value: object, what: str) -> float:
    """``value`` as a finite float, or a ``CommandError`` naming ``what``.

    The one door every command value comes through. Only real numbers pass:
    a string such as ``"0.5"``, a boolean or an array is refused rather than
    converted, because a command that means something other than what was
    written must not move a robot. An integer too large for a float
    (``10**400``) is refused too, where ``float`` would raise ``OverflowError``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.integer, np.floating)):
        raise CommandError(f"{what}: expected a real number, got {type(value).__name__} {_short(value)}")
    try:
        x = float(value)
    except (OverflowError, TypeError, ValueError):
        raise CommandError(f"{what}: {_short(value)} does not fit a float") from None
    if not math.isfinite(x):
        raise CommandError(f"{what}: non-finite value {x}")
    return x


def _short(value: object, limit: int = 40) -> str:
    if isinstance(value, int) and value.bit_length() >= 128:
        return f"an integer of {value.bit_length()} bits"
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def to_vector(
    command: Sequence[float] | np.ndarray | Mapping[str, float], names: tuple[str, ...], what: str
) -> np.ndarray:
    """One finite float per joint of ``names``, or a ``CommandError`` saying what is wrong.

    A mapping names its joints (the others get 0); a sequence or a 1-D numeric
    array gives every joint in order. Anything else (a string, a 2-D array
    whose size happens to match, booleans) is refused.
    """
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
                vec[i] = real_number(command[n], f"{what}: {n}")
        return vec
    if isinstance(command, np.ndarray) and command.ndim != 1:
        raise CommandError(f"{what}: expected a 1-D array of {len(names)} values, got shape {command.shape}")
    if isinstance(command, np.ndarray) and command.dtype.kind in "fiu":
        vec = np.asarray(command, dtype=float)  # the control loops' own path, every tick: as it always did
    elif isinstance(command, (list, tuple)) or (isinstance(command, np.ndarray) and command.dtype.kind == "O"):
        vec = np.array([real_number(x, f"{what}: {names[i] if i < len(names) else f'value {i}'}")
                        for i, x in enumerate(command)], dtype=float)
    else:
        raise CommandError(f"{what}: expected {len(names)} numbers ({', '.join(names)}) as a list, a 1-D "
                           f"array or a mapping, got {type(command).__name__} {_short(command)}")
    if vec.shape != (len(names),):
        raise CommandError(f"{what}: expected {len(names)} values ({', '.join(names)}), got {vec.size}")
    bad = [names[i] for i in np.flatnonzero(~np.isfinite(vec))]
    if bad:
        raise CommandError(f"{what}: non-finite value for {', '.join(bad)}; the part was stopped")
    return vec


APPROACH_TICKS = 3.0
# ticks a braking plan counts a joint as still moving before it brakes: the command reaches the robot a tick
# after the reading it was computed from, and braking tick by tick costs about another
BRAKING_REACTION_TICKS = 2.0


def braking_speed(room: np.ndarray, accel: np.ndarray, reaction: float) -> np.ndarray:
    """The highest speed from which a joint still stops within ``room``: it keeps going for ``reaction``
    s (until the next command takes effect) and then brakes at ``accel``.

    From ``v * T + v**2 / (2 a) = d``. A joint with no known acceleration (0) has no such bound.
    """
    a = np.where(accel > 0.0, accel, 1.0)
    v = a * (np.sqrt(reaction * reaction + 2.0 * room / a) - reaction)
    return np.where(accel > 0.0, v, np.inf)


def velocity_window(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, accel: np.ndarray | None, dt: float, horizon: float,
    held: np.ndarray | None = None, step: np.ndarray | float = 0.0, back_inside: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """The velocities (lowest, highest) a joint at ``q`` may be given this tick under the braking plan.

    Toward a bound, no faster than reaches it in ``horizon`` s, nor than can
    still stop there (``braking_speed``, reacting ``BRAKING_REACTION_TICKS``
    late); where ``accel`` > 0, within ``step`` of the ``held`` velocity. Where
    the two conflict the bound wins: a joint near its limit brakes harder than
    the plan rather than pass it. The safety layer (``limit_velocity``) and the
    whole-body QP (its step bounds) share this one rule, so the QP plans the
    step the layer lets through. ``back_inside``: a joint outside its range
    must come back within ``horizon`` (the QP's bounds); otherwise it may stay.
    """
    d_up, d_dn = upper - q, q - lower
    room_up, room_dn = np.maximum(d_up, 0.0), np.maximum(d_dn, 0.0)
    if not back_inside:
        d_up, d_dn = room_up, room_dn
    s_up, s_dn = d_up / horizon, d_dn / horizon  # the speeds that reach each bound within the horizon
    if accel is None:
        return -s_dn, s_up
    reaction = BRAKING_REACTION_TICKS * dt
    v_up = np.minimum(s_up, braking_speed(room_up, accel, reaction))
    v_dn = np.minimum(-np.minimum(s_dn, braking_speed(room_dn, accel, reaction)), v_up)
    if held is None:
        return v_dn, v_up
    lo = np.where(accel > 0.0, np.maximum(v_dn, np.minimum(held - step, v_up)), v_dn)
    hi = np.where(accel > 0.0, np.minimum(v_up, np.maximum(held + step, v_dn)), v_up)
    return lo, hi


def limit_velocity(
    v: np.ndarray, q: np.ndarray, limits: JointLimits, dt: float, held: np.ndarray | None = None,
    step_dt: float | None = None,
) -> np.ndarray:
    """Clamp to the velocity limits, then to ``velocity_window``.

    Toward a limit the speed is at most ``distance / (APPROACH_TICKS * dt)``: the
    joint closes in exponentially, so it arrives slowly. Where the limits know
    the servos' braking acceleration, the speed is also held to what can still
    stop at the limit (``braking_speed``, reacting two ticks late: the command
    arrives a tick after ``q`` was read, and braking tick by tick costs about
    another), and each command differs from the ``held`` one by at most
    ``acceleration * step_dt`` (``step_dt``: the time since ``held`` was set, at
    most ``dt``; ``dt`` if not given): a joint is slowed early enough from any allowed
    speed, and no step flings it or its neighbours. On a robot with latency,
    ``q`` should be where the joints will be once the commands in flight have
    run (``SafeArm.expected_positions``). A joint already outside its
    (margined) range may only move back inside.
    """
    # minimum/maximum rather than clip: the same bounds, without clip's per-call overhead (every tick)
    v = np.maximum(np.minimum(v, limits.velocity), -limits.velocity)
    a = limits.acceleration
    step = 0.0 if a is None else a * (dt if step_dt is None else step_dt)
    lo, hi = velocity_window(q, limits.lower, limits.upper, a, dt, APPROACH_TICKS * dt, held, step)
    return np.minimum(np.maximum(v, lo), hi)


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
