"""Reading a whole recording into time-indexed series: what the replay backend and ``romeo replay`` work from.

The file is untrusted input. It is walked record by record with CRCs checked
(``salvage.McapWalk``); a damaged chunk is skipped and the others kept, a file
cut short is read up to its last complete chunk, and ``note`` says which log
times were lost. The metadata has no CRC and a replay trusts it (a clock step
of -0.005 s froze the replay clock for good), so every value romeo writes is
checked for type and range (``check_metadata``). Messages are decoded only with
protobuf (Foxglove's schemas) and JSON (romeo's two schemas); a message that
does not decode, or whose image size disagrees with its header, is skipped and
counted, never trusted. Nothing is unpickled or evaluated.

Frames are held in memory as their raw bytes (about 2 MB per VGA RGB-D frame),
which suits episodes whose app reads the camera when it needs to.
"""

from __future__ import annotations

import bisect
import json
import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from romeo_sdk.recording.recorder import RecordingError
from romeo_sdk.recording.salvage import MAGIC, RECORD_LIMIT, LostSpan, McapWalk, open_recording

__all__ = ["MAGIC", "RECORD_LIMIT", "RecordStream", "RecordedFrame", "Recording", "Series", "check_metadata"]


class RecordStream:
    """The records of an MCAP file in order, damaged stretches skipped (``salvage.McapWalk``).

    After iterating, ``complete`` says whether the file was whole (footer reached, nothing
    damaged), ``note`` what was lost and why, and ``lost`` the stretches skipped with their log
    times. A path that is no regular file (a directory, a FIFO, a device, /proc) is refused by
    what it is, without reading from it.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        f, self.size = open_recording(self.path)
        with f:
            try:
                magic = f.read(len(MAGIC))
            except OSError as e:
                raise RecordingError(f"cannot read {self.path}: {e.strerror}") from None
        if magic != MAGIC:
            raise RecordingError(f"{self.path} is not an MCAP file (no MCAP magic at its start)")
        self.complete = False
        self.note = ""
        self.lost: list[LostSpan] = []

    def __iter__(self) -> Iterator[Any]:
        f, size = open_recording(self.path)
        with f:
            walk = McapWalk(f, size, self.path)
            yield from walk.records()
        self.note = walk.note()
        self.complete, self.lost = walk.complete, walk.lost


class Series:
    """Samples of one quantity at increasing log times (ns); ``at`` is a bisection (the replay's hot path)."""

    def __init__(self) -> None:
        self.ns: list[int] = []
        self.values: list[Any] = []
        self._sorted = True

    def add(self, ns: int, value: Any) -> None:
        if self.ns and ns < self.ns[-1]:
            self._sorted = False
        self.ns.append(ns)
        self.values.append(value)

    def at(self, ns: int) -> tuple[int, Any] | None:
        """The latest sample at or before ``ns``, or ``None`` before the first."""
        if not self._sorted:
            order = sorted(range(len(self.ns)), key=self.ns.__getitem__)
            self.ns = [self.ns[i] for i in order]
            self.values = [self.values[i] for i in order]
            self._sorted = True
        i = bisect.bisect_right(self.ns, ns) - 1
        return None if i < 0 else (self.ns[i], self.values[i])

    def __len__(self) -> int:
        return len(self.ns)


@dataclass(frozen=True)
class RecordedFrame:
    stamp: float
    frame_id: int
    resolution: str
    intrinsics: dict[str, float]
    T_base_camera: np.ndarray
    rgb: bytes
    depth: bytes
    depth_encoding: str  # 32FC1 (m, exact) or 16UC1 (mm)


@dataclass
class Recording:
    path: str
    complete: bool = False
    note: str = ""
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    joints: dict[str, Series] = field(default_factory=dict)  # name -> (stamp, position, velocity)
    hands: dict[str, Series] = field(default_factory=dict)  # joint -> aperture
    holding: dict[str, Series] = field(default_factory=dict)  # joint -> whether it held something
    frames: dict[tuple[str, str], Series] = field(default_factory=dict)  # (camera, resolution) -> RecordedFrame
    # the streams a re-run is compared with, in recorded order: (ns, payload)
    commands: dict[str, list[tuple[int, tuple[str, ...], tuple[float, ...]]]] = field(default_factory=dict)
    events: dict[str, list[tuple[int, str, str]]] = field(default_factory=dict)  # log name -> (ns, level, text)
    transforms: dict[str, list[tuple[int, tuple[float, ...]]]] = field(default_factory=dict)  # child -> pose
    skipped: dict[str, int] = field(default_factory=dict)  # topic -> messages that did not decode
    lost: list[LostSpan] = field(default_factory=list)  # stretches of a damaged file that were skipped

    @property
    def duration_s(self) -> float:
        return 0.0 if self.start_ns is None or self.end_ns is None else (self.end_ns - self.start_ns) / 1e9

    @property
    def clock_step(self) -> float | None:
        raw = self.metadata.get("romeo", {}).get("clock_step")
        try:
            return float(raw) if raw else None
        except ValueError:
            return None

    @property
    def command_latency(self) -> float:
        """The latency the recorded robot declared (0 when none: a simulator's)."""
        try:
            return max(0.0, float(self.metadata.get("romeo", {}).get("command_latency", 0.0)))
        except ValueError:
            return 0.0

    def sensor_frames(self) -> list[str]:
        """Frames the recorder's tap logged beside the camera frames (not the app's)."""
        try:
            names = json.loads(self.metadata.get("romeo", {}).get("sensor_frames", "[]"))
        except ValueError:
            return []
        return [str(n) for n in names] if isinstance(names, list) else []

    def dropped(self) -> int | None:
        raw = self.metadata.get("romeo.stats", {}).get("dropped_messages")
        return int(raw) if raw is not None and raw.isdigit() else None

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        stream = RecordStream(path)
        out = cls(str(stream.path))
        _Decoder(out).run(stream)
        out.complete, out.note, out.lost = stream.complete, stream.note, stream.lost
        if out.start_ns is None:
            why = stream.note or "the file is empty"
            orphans = sum(n for k, n in out.skipped.items() if k.startswith("channel "))
            if orphans:
                why += f"; {orphans} messages were read whose channels were defined only in what was lost"
            raise RecordingError(f"{stream.path}: no messages could be read ({why})")
        check_metadata(out.metadata, stream.path)
        return out


def _number(lo: float, hi: float, unit: str) -> Callable[[str], str]:
    def check(raw: str) -> str:
        try:
            x = float(raw)
        except ValueError:
            x = math.nan
        return "" if math.isfinite(x) and lo <= x <= hi else f"a number of {unit} in [{lo:g}, {hi:g}]"
    return check


def _count(raw: str) -> str:
    return "" if raw.isdigit() and len(raw) <= 15 else "a count (digits, 0 or more)"


def _seed(raw: str) -> str:
    return "" if raw == "None" or re.fullmatch(r"-?\d{1,20}", raw) else "an integer seed or None"


def _name(raw: str) -> str:
    """A profile's or an app's name; not a path (a name is looked up where profiles and apps live)."""
    ok = re.fullmatch(r"[^/\\\x00-\x1f\x7f]{1,100}", raw) and raw.strip() and not raw.endswith(".toml")
    return "" if ok else "a name of up to 100 printable characters, not a path"


def _json(kind: type, items: type | None = None) -> Callable[[str], str]:
    what = {dict: "a JSON object", list: "a JSON list"}[kind] + (" of strings" if items is str else "")

    def check(raw: str) -> str:
        try:
            value = json.loads(raw)
        except ValueError:
            return what
        if not isinstance(value, kind):
            return what
        values = value.values() if isinstance(value, dict) else value
        return "" if items is None or all(isinstance(v, items) for v in values) else what
    return check


# Every metadata value romeo writes, and what it must be; values it does not write (an app's own under
# romeo.app, which the app checks, a later version's) are left alone
METADATA_CHECKS: dict[tuple[str, str], Callable[[str], str]] = {
    ("romeo", "clock_step"): _number(1e-5, 1.0, "seconds"),
    ("romeo", "command_latency"): _number(0.0, 1.0, "seconds"),
    ("romeo", "robot"): _name,
    ("romeo", "seed"): _seed,
    ("romeo", "sensor_frames"): _json(list, str),
    ("romeo", "versions"): _json(dict, str),
    ("romeo", "door_spec"): _json(dict),
    ("romeo.stats", "written_messages"): _count,
    ("romeo.stats", "dropped_messages"): _count,
    ("romeo.app", "app"): _name,
}


def check_metadata(metadata: Mapping[str, Mapping[str, str]], path: str | Path = "the recording") -> None:
    """RecordingError naming the first metadata value that makes no sense, what it is and what it must be.

    Why refuse rather than guess: metadata has no CRC, and a replay runs on it. A clock step of
    -0.005 s (an edit of one character) froze the replay clock, and ``romeo replay --check`` spun
    at full CPU for good; a robot name that is a path would have loaded a profile from anywhere.
    """
    for (record, key), check in METADATA_CHECKS.items():
        raw = metadata.get(record, {}).get(key)
        if raw is None:
            continue
        expected = check(raw)
        if expected:
            shown = raw if len(raw) <= 60 else raw[:57] + "..."
            raise RecordingError(f"{path}: metadata [{record}] {key} = {shown!r} makes no sense: it must be "
                                 f"{expected}; the file is damaged or was edited (record the run again, or "
                                 f"restore {key})")


_PROTO = {
    "foxglove.RawImage": ("foxglove_schemas_protobuf.RawImage_pb2", "RawImage"),
    "foxglove.JointStates": ("foxglove_schemas_protobuf.JointStates_pb2", "JointStates"),
    "foxglove.FrameTransform": ("foxglove_schemas_protobuf.FrameTransform_pb2", "FrameTransform"),
    "foxglove.Log": ("foxglove_schemas_protobuf.Log_pb2", "Log"),
}
_LEVELS = {1: "DEBUG", 2: "INFO", 3: "WARNING", 4: "ERROR", 5: "FATAL"}


class _Decoder:
    def __init__(self, rec: Recording) -> None:
        import importlib

        self.rec = rec
        self.classes = {name: getattr(importlib.import_module(mod), cls) for name, (mod, cls) in _PROTO.items()}
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, tuple[str, str, str]] = {}  # id -> (topic, schema name, encoding)
        self.pending: dict[tuple[str, int], dict[str, Any]] = {}  # (camera, ns) -> parts of a frame

    def run(self, stream: RecordStream) -> None:
        from mcap.records import Channel, Message, Metadata, Schema

        for r in stream:
            if isinstance(r, Schema):
                self.schemas[r.id] = (r.name, r.encoding)
            elif isinstance(r, Channel):
                self.channels[r.id] = (r.topic, self.schemas.get(r.schema_id, ("", ""))[0], r.message_encoding)
            elif isinstance(r, Metadata):
                self.rec.metadata[r.name] = dict(r.metadata)
            elif isinstance(r, Message) and r.channel_id not in self.channels:  # defined in a chunk that was lost
                key = f"channel {r.channel_id} (its definition was lost)"
                self.rec.skipped[key] = self.rec.skipped.get(key, 0) + 1
            elif isinstance(r, Message):
                ns = int(r.log_time)
                self.rec.start_ns = ns if self.rec.start_ns is None else min(self.rec.start_ns, ns)
                self.rec.end_ns = ns if self.rec.end_ns is None else max(self.rec.end_ns, ns)
                topic, schema, enc = self.channels[r.channel_id]
                try:
                    self._message(topic, schema, enc, ns, r.data)
                except Exception:  # undecodable or inconsistent: skipped and counted, never trusted
                    self.rec.skipped[topic] = self.rec.skipped.get(topic, 0) + 1
        for camera, _ns in self.pending:  # frames missing a part (cut off at the end)
            self.rec.skipped[f"/{camera}/*"] = self.rec.skipped.get(f"/{camera}/*", 0) + 1

    def _message(self, topic: str, schema: str, enc: str, ns: int, data: bytes) -> None:
        if enc == "json":
            body = json.loads(data)
            if not isinstance(body, dict):
                raise ValueError("not an object")
            if schema == "romeo.HandState":
                joint = str(body["joint"])
                for name, table, cast in (("aperture", self.rec.hands, float), ("holding", self.rec.holding, bool)):
                    if name in body:
                        if joint not in table:
                            table[joint] = Series()
                        table[joint].add(ns, cast(body[name]))
            elif schema == "romeo.FrameInfo":
                self._frame_part(topic, ns, "info", body)
            return
        cls = self.classes.get(schema)
        if enc != "protobuf" or cls is None:
            return
        msg = cls()
        msg.ParseFromString(data)
        if schema == "foxglove.JointStates":
            if topic == "/joint_states":
                stamp = msg.timestamp.seconds + msg.timestamp.nanos * 1e-9
                joints = self.rec.joints
                for j in msg.joints:
                    series = joints.get(j.name)
                    if series is None:
                        series = joints[j.name] = Series()
                    series.add(ns, (stamp, j.position, j.velocity))
            elif topic.startswith("/commands/"):
                part = topic.split("/", 2)[2]
                vals = tuple(j.velocity if part == "velocities" else j.position for j in msg.joints)
                self.rec.commands.setdefault(part, []).append((ns, tuple(j.name for j in msg.joints), vals))
        elif schema == "foxglove.Log":
            self.rec.events.setdefault(msg.name, []).append((ns, _LEVELS.get(msg.level, "INFO"), msg.message))
        elif schema == "foxglove.FrameTransform":
            t, q = msg.translation, msg.rotation
            self.rec.transforms.setdefault(msg.child_frame_id, []).append(
                (ns, (t.x, t.y, t.z, q.x, q.y, q.z, q.w)))
        elif schema == "foxglove.RawImage" and topic.count("/") == 2:
            kind = topic.rsplit("/", 1)[1]
            if kind in ("rgb", "depth"):
                bpp = {"rgb8": 3, "32FC1": 4, "16UC1": 2}.get(msg.encoding)
                if bpp is None or len(msg.data) != msg.width * msg.height * bpp or msg.step != msg.width * bpp:
                    raise ValueError(f"image {msg.width}x{msg.height} {msg.encoding} has {len(msg.data)} bytes")
                self._frame_part(topic, ns, kind, msg)

    def _frame_part(self, topic: str, ns: int, kind: str, value: Any) -> None:
        camera = topic.split("/")[1]
        parts = self.pending.setdefault((camera, ns), {})
        parts[kind] = value
        if len(parts) == 3:
            del self.pending[(camera, ns)]
            info, rgb, depth = parts["info"], parts["rgb"], parts["depth"]
            k = info["intrinsics"]
            if (rgb.width, rgb.height) != (k["width"], k["height"]) or (depth.width, depth.height) != (
                    k["width"], k["height"]) or rgb.encoding != "rgb8":
                raise ValueError("frame parts disagree on the image size")
            T = np.asarray(info["T_base_camera"], float).reshape(4, 4)
            frame = RecordedFrame(float(info["stamp"]), int(info["frame_id"]), str(info["resolution"]),
                                  {n: float(k[n]) for n in ("fx", "fy", "cx", "cy", "min_range", "max_range",
                                                             "width", "height")},
                                  T, rgb.data, depth.data, depth.encoding)
            key = (camera, frame.resolution)
            if key not in self.rec.frames:
                self.rec.frames[key] = Series()
            self.rec.frames[key].add(ns, frame)
