"""Reading a whole recording into time-indexed series: what the replay backend and ``romeo replay`` work from.

The file is untrusted input. It is streamed record by record with CRCs
checked (``stream_records``); a file cut short or corrupted is read up to the
last complete chunk and ``note`` says what was recovered. Messages are decoded
only with protobuf (Foxglove's schemas) and JSON (romeo's two schemas); a
message that does not decode, or whose image size disagrees with its header,
is skipped and counted, never trusted. Nothing is unpickled or evaluated.

Frames are held in memory as their raw bytes (about 2 MB per VGA RGB-D frame),
which suits episodes whose app reads the camera when it needs to.
"""

from __future__ import annotations

import bisect
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from romeo_sdk.recording.recorder import RecordingError

MAGIC = b"\x89MCAP0\r\n"
RECORD_LIMIT = 512 * 1024 * 1024  # a corrupted length field must not make us allocate the moon


class RecordStream:
    """The records of an MCAP file in order, stopping quietly at the first broken one.

    After iterating, ``complete`` says whether the footer was reached and ``note``
    says where and why reading stopped, if it stopped early.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingError(f"recording not found: {self.path}")
        self.size = self.path.stat().st_size
        with self.path.open("rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise RecordingError(f"{self.path} is not an MCAP file (no MCAP magic at its start)")
        self.complete = False
        self.note = ""

    def __iter__(self) -> Iterator[Any]:
        from mcap.records import Footer
        from mcap.stream_reader import StreamReader

        with self.path.open("rb") as f:
            try:
                for rec in StreamReader(f, validate_crcs=True, record_size_limit=RECORD_LIMIT).records:
                    if isinstance(rec, Footer):
                        self.complete = True
                    yield rec
            except Exception as e:  # truncated or corrupted: keep what was read before
                self.note = (f"the file ends or breaks near byte {f.tell()} of {self.size} "
                             f"({type(e).__name__}); everything before it was recovered")
        if not self.complete and not self.note:
            self.note = "the file has no footer (the run did not finish); everything in it was recovered"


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
        out.complete, out.note = stream.complete, stream.note
        if out.start_ns is None:
            raise RecordingError(f"{stream.path}: no messages could be read ({stream.note or 'the file is empty'})")
        return out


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
            elif isinstance(r, Message) and r.channel_id in self.channels:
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
