"""Holding a re-run to its recording: commands, app events and app transforms, in recorded order.

A replay feeds the app the recorded sensors; if the app is deterministic, it
must then issue the very commands, phase events and handle estimates it issued
when the recording was made. ``Expectation`` takes the re-run's outputs as
they happen and reports, per stream, how many matched and where the first
departure was. A recording from a lock-step simulator (fixed clock step, exact
float depth, nothing dropped) is held bit for bit, stamps included; any other
with ``tolerance`` on values and without stamps, since a wall-clock robot's
instants cannot recur.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from romeo_sdk.events import EventSink
from romeo_sdk.geometry import R_to_quat
from romeo_sdk.recording.reader import Recording

LOOSE_TOLERANCE = 1e-3  # rad, rad/s, m, quaternion units: for recordings that cannot be re-run exactly


@dataclass
class StreamCheck:
    name: str
    recorded: int
    compared: int = 0
    departures: int = 0
    max_diff: float = 0.0
    first_departure: str = ""

    @property
    def missing(self) -> int:
        """Recorded items the re-run never produced."""
        return max(0, self.recorded - self.compared)

    @property
    def ok(self) -> bool:
        return self.departures == 0 and self.missing == 0

    def depart(self, text: str) -> None:
        self.departures += 1
        if not self.first_departure:
            self.first_departure = text


@dataclass
class ReplayReport:
    recording: str
    exact: bool
    tolerance: float
    streams: list[StreamCheck] = field(default_factory=list)
    ended_at_s: float | None = None  # the re-run asked for data past the recording's end
    note: str = ""  # what the recording itself lacked (cut short, drops)
    digest: str = ""  # of everything the re-run produced, stamps included: equal digests, equal re-runs
    title: str = "replay check"

    @property
    def ok(self) -> bool:
        return self.ended_at_s is None and all(s.ok for s in self.streams)

    def to_dict(self) -> dict:
        return {"recording": self.recording, "ok": self.ok, "exact": self.exact, "tolerance": self.tolerance,
                "ended_at_s": self.ended_at_s, "note": self.note, "digest": self.digest,
                "streams": [{"name": s.name, "recorded": s.recorded, "compared": s.compared,
                             "departures": s.departures, "missing": s.missing, "max_diff": s.max_diff,
                             "first_departure": s.first_departure} for s in self.streams]}

    def render(self) -> str:
        how = "bit for bit, stamps included" if self.exact else f"within {self.tolerance:g}, stamps not compared"
        lines = [f"{self.title} of {self.recording} ({how}): {'SAME' if self.ok else 'DEPARTS'}"]
        if self.note:
            lines.append(f"  recording: {self.note}")
        w = max((len(s.name) for s in self.streams), default=8)
        for s in self.streams:
            state = "same" if s.ok else f"{s.departures} departed, {s.missing} missing"
            lines.append(f"  {s.name:<{w}}  {s.compared:>6}/{s.recorded:<6} {state}"
                         + (f"  max diff {s.max_diff:.3g}" if s.max_diff else ""))
            if s.first_departure:
                lines.append(f"  {'':<{w}}  first: {s.first_departure}")
        if self.ended_at_s is not None:
            lines.append(f"  the re-run went past the recording's end (asked for data at {self.ended_at_s:.3f} s)")
        return "\n".join(lines)


class Expectation(EventSink):
    """The recorded streams a re-run is compared with as it runs.

    It also takes ``log_event``/``log_transform`` calls as a recorder would, so
    an app that reports its phases and estimates to ``robot.hardware.recorder``
    is checked without knowing it runs on a replay.
    """

    def __init__(self, recording: Recording, exact: bool, tolerance: float = 0.0) -> None:
        self.rec = recording
        self.exact = exact
        self.tolerance = 0.0 if exact and tolerance == 0.0 else (tolerance or LOOSE_TOLERANCE)
        sensor_frames = {f"{cam}_optical" for cam, _ in recording.frames} | set(recording.sensor_frames())
        self._commands = dict(recording.commands)
        self._events = {n: v for n, v in recording.events.items() if n != "romeo"}  # not the tap's own
        self._transforms = {c: v for c, v in recording.transforms.items() if c not in sensor_frames}
        self.checks: dict[str, StreamCheck] = {}
        for kind, table in (("commands", self._commands), ("events", self._events),
                            ("transforms", self._transforms)):
            for key, items in sorted(table.items()):
                self.checks[f"{kind}/{key}"] = StreamCheck(f"{kind}/{key}", len(items))
        self.ended_at_s: float | None = None
        # what the re-run produced, hashed bit for bit as it comes: two re-runs of one recording
        # are compared with each other by this, whether or not they match the recording
        self._digest = hashlib.sha256()

    def _hash(self, stream: str, stamp: float, *parts) -> None:
        h = self._digest
        h.update(stream.encode())
        h.update(np.float64(stamp).tobytes())
        for part in parts:
            h.update(b"\0")
            h.update(part.encode() if isinstance(part, str) else np.ascontiguousarray(part, np.float64).tobytes())

    # --------------------------------------------------------------- streams
    def _next(self, name: str, table: dict, key: str) -> tuple[StreamCheck, tuple | None]:
        check = self.checks.get(name)
        if check is None:
            check = self.checks[name] = StreamCheck(name, 0)
        items = table.get(key, [])
        i = check.compared
        check.compared += 1
        return check, (items[i] if i < len(items) else None)

    def _when(self, check: StreamCheck, rec_ns: int, now: float, what: str) -> bool:
        if self.exact and rec_ns != round(now * 1e9):
            check.depart(f"#{check.compared - 1} {what} at {now:.4f} s, recorded at {rec_ns / 1e9:.4f} s")
            return False
        return True

    def command(self, part: str, names, values, now: float) -> None:
        check, rec = self._next(f"commands/{part}", self._commands, part)
        i = check.compared - 1
        vals = np.asarray(values, float)
        self._hash(check.name, now, "\0".join(names), vals)
        if rec is None:
            check.depart(f"#{i} at {now:.4f} s: the recording has no command #{i} on {part}")
            return
        rec_ns, rec_names, rec_vals = rec
        if tuple(names) != rec_names:
            check.depart(f"#{i} at {now:.4f} s: joints {list(names)} where the recording has {list(rec_names)}")
            return
        if not self._when(check, rec_ns, now, f"{part} command"):
            return
        diff = np.abs(vals - np.asarray(rec_vals, float))
        worst = int(np.argmax(diff)) if diff.size else 0
        d = float(diff[worst]) if diff.size else 0.0
        check.max_diff = max(check.max_diff, d)
        if (d != 0.0 if self.exact else d > self.tolerance) or not np.all(np.isfinite(vals)):
            check.depart(f"#{i} at {now:.4f} s: {names[worst]} {vals[worst]:+.6g} where the recording has "
                         f"{rec_vals[worst]:+.6g} ({d:.3g} off)")

    def log_event(self, text: str, stamp: float, level: str = "INFO", name: str = "romeo") -> None:
        check, rec = self._next(f"events/{name}", self._events, name)
        i = check.compared - 1
        self._hash(check.name, stamp, level, text)
        if rec is None:
            check.depart(f"#{i} at {stamp:.4f} s: '{text}', which the recording does not have")
        elif rec[2] != text or rec[1] != level:
            check.depart(f"#{i} at {stamp:.4f} s: '{text}' where the recording has '{rec[2]}'")
        else:
            self._when(check, rec[0], stamp, f"'{text}'")

    def log_transform(self, parent: str, child: str, T: np.ndarray, stamp: float) -> None:
        q = R_to_quat(np.asarray(T, float)[:3, :3])
        self.pose(parent, child, np.array([T[0, 3], T[1, 3], T[2, 3], q[0], q[1], q[2], q[3]], float), stamp)

    def pose(self, parent: str, child: str, pose: np.ndarray, stamp: float) -> None:
        """A transform as the recording stores it: position and quaternion (x, y, z, qx, qy, qz, qw)."""
        check, rec = self._next(f"transforms/{child}", self._transforms, child)
        i = check.compared - 1
        mine = np.asarray(pose, float)
        self._hash(check.name, stamp, parent, mine)
        if rec is None:
            check.depart(f"#{i} at {stamp:.4f} s: a {child} the recording does not have")
            return
        d = float(np.max(np.abs(mine - np.asarray(rec[1], float))))
        check.max_diff = max(check.max_diff, d)
        if d != 0.0 if self.exact else d > self.tolerance:
            pos = 1000 * float(np.linalg.norm(mine[:3] - np.asarray(rec[1][:3])))
            check.depart(f"#{i} at {stamp:.4f} s: {child} {pos:.3f} mm from the recorded one ({d:.3g} off)")
        else:
            self._when(check, rec[0], stamp, child)

    def log_handle_marker(self, T_base_handle: np.ndarray, length: float, stamp: float) -> None:
        """Markers are drawn from the handle estimates, which are compared already."""

    def add_metadata(self, name: str, data: dict) -> None:
        """A re-run's metadata is not compared (the app's configuration is what the re-run was given)."""

    # ----------------------------------------------------------------- report
    def report(self, note: str = "") -> ReplayReport:
        return ReplayReport(self.rec.path, self.exact, self.tolerance, list(self.checks.values()),
                            self.ended_at_s, note, self._digest.hexdigest())
