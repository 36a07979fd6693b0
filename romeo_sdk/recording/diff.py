"""Two recordings of what should be the same run, compared stream by stream: ``romeo diff A.mcap B.mcap``.

A seeded simulation run is meant to repeat bit for bit, and a refactor that
changes nothing must leave a run's recording as it was. ``replay --check``
asks that of the app alone (the recorded sensors fed back); this asks it of
the whole loop, physics and rendering included: B's commands, phase events and
estimates are held to A's exactly as a re-run's would be (``Expectation``),
and so are the sensors, every joint sample and every camera frame's bytes.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from romeo_sdk.recording.compare import Expectation, ReplayReport, StreamCheck
from romeo_sdk.recording.reader import Recording


def diff_recordings(a: str | Path | Recording, b: str | Path | Recording, tolerance: float = 0.0) -> ReplayReport:
    """B held to A. Bit for bit, stamps included, where both come from a lock-step simulator."""
    ra = a if isinstance(a, Recording) else Recording.load(a)
    rb = b if isinstance(b, Recording) else Recording.load(b)
    exact = tolerance == 0.0 and ra.clock_step is not None and rb.clock_step == ra.clock_step
    expect = Expectation(ra, exact, tolerance)
    for part, items in sorted(rb.commands.items()):
        for ns, names, values in items:
            expect.command(part, names, values, ns / 1e9)
    for name, items in sorted(rb.events.items()):
        if name == "romeo":  # the recorder's own notes (wall-clock facts), not the run's
            continue
        for ns, level, text in items:
            expect.log_event(text, ns / 1e9, level, name)
    sensor_frames = {f"{cam}_optical" for cam, _ in rb.frames} | set(rb.sensor_frames())
    for child, items in sorted(rb.transforms.items()):
        if child in sensor_frames:
            continue
        for ns, pose in items:
            expect.pose("", child, np.asarray(pose, float), ns / 1e9)
    report = expect.report(_notes(ra, rb))
    report.streams += [_joints(ra, rb, exact, expect.tolerance), *_frames(ra, rb)]
    report.recording = f"{rb.path} against {ra.path}"
    report.title = "diff"
    return report


def _notes(ra: Recording, rb: Recording) -> str:
    notes = [f"{r.path}: {r.note}" for r in (ra, rb) if r.note and not r.complete]
    notes += [f"{r.path}: the recorder dropped {r.dropped()} messages" for r in (ra, rb) if r.dropped()]
    return "; ".join(notes)


def _joints(ra: Recording, rb: Recording, exact: bool, tolerance: float) -> StreamCheck:
    """Every joint sample (stamp, position, velocity), in order: the physics repeated, or not."""
    check = StreamCheck("sensors/joints", sum(len(s) for s in ra.joints.values()))
    for name in sorted(set(ra.joints) | set(rb.joints)):
        sa, sb = ra.joints.get(name), rb.joints.get(name)
        if sa is None or sb is None:
            check.depart(f"joint {name} is in only one of the recordings")
            continue
        for i, (na, va, nb, vb) in enumerate(zip(sa.ns, sa.values, sb.ns, sb.values, strict=False)):
            check.compared += 1
            d = float(np.max(np.abs(np.asarray(va[1:], float) - np.asarray(vb[1:], float))))
            check.max_diff = max(check.max_diff, d)
            if (exact and (na != nb or d != 0.0)) or (not exact and d > tolerance):
                check.depart(f"{name} sample #{i} at {nb / 1e9:.4f} s: position {vb[1]:+.6g}, "
                             f"{va[1]:+.6g} in the other ({d:.3g} off)")
        if len(sb) > len(sa):
            check.depart(f"{name}: {len(sb) - len(sa)} samples more than the other recording")
    return check


def _frames(ra: Recording, rb: Recording) -> list[StreamCheck]:
    """Camera frames, bytes hashed: a renderer or noise model that does not repeat shows here first."""
    out = []
    for key in sorted(set(ra.frames) | set(rb.frames)):
        sa, sb = ra.frames.get(key), rb.frames.get(key)
        check = StreamCheck(f"sensors/{key[0]}/{key[1]}", len(sa) if sa is not None else 0)
        if sa is None or sb is None:
            check.depart(f"{key[0]} {key[1]} frames are in only one of the recordings")
        else:
            for i, (fa, fb) in enumerate(zip(sa.values, sb.values, strict=False)):
                check.compared += 1
                if (fa.stamp, _digest(fa)) != (fb.stamp, _digest(fb)):
                    check.depart(f"frame #{i} at {fb.stamp:.4f} s differs (stamp, pose or pixels)")
            if len(sb) > len(sa):
                check.depart(f"{len(sb) - len(sa)} frames more than the other recording")
        out.append(check)
    return out


def _digest(frame) -> str:
    h = hashlib.sha256(frame.rgb)
    h.update(frame.depth)
    h.update(np.ascontiguousarray(frame.T_base_camera, np.float64).tobytes())
    return h.hexdigest()
