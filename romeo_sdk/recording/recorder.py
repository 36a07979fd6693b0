"""Recorder: a bounded queue and a writer thread in front of an MCAP file.

Why a thread: serialising and compressing a VGA RGB-D frame takes milliseconds,
which the control loop cannot spend. The loop only enqueues (never blocks); a
full queue drops the message and counts it. Chunks are small (about a second of
camera data at most), so a run killed mid-way loses at most the chunk being
written: everything before it is readable (``romeo inspect`` recovers it).

``compression``: zstd chunks by default; ``lz4`` halves the writer thread's
compression time (3.0 ms against 5.3 per VGA RGB-D frame) for files 1.7 to 2.5 times
larger. Both are MCAP's standard chunk compressions and open in Foxglove.
"""

from __future__ import annotations

import json
import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from romeo_sdk.errors import RomeoError
from romeo_sdk.events import EventSink

CHUNK_BYTES = 4 * 1024 * 1024  # ~0.2 s of VGA RGB-D at 15 Hz: the loss bound after a crash
CHUNK_SECONDS = 1.0  # and at least this often, in log time
# Messages waiting for the writer. Camera frames are bounded on their own (each holds ~2 MB at VGA), so
# the small messages of a busy control loop are never dropped while the writer compresses a frame.
QUEUE_SIZE = 8192
QUEUED_FRAMES = 24

# JSON schemas of the two romeo channels Foxglove's well-known schemas have no place for
JSON_SCHEMAS: dict[str, dict] = {
    "romeo.FrameInfo": {
        "type": "object", "title": "romeo.FrameInfo",
        "description": "Per-frame data a replay needs exactly: the optical pose as a row-major 4x4, "
                       "the intrinsics with the valid depth range, the frame id and resolution name.",
        "properties": {"stamp": {"type": "number"}, "frame_id": {"type": "integer"},
                       "resolution": {"type": "string"}, "intrinsics": {"type": "object"},
                       "T_base_camera": {"type": "array", "items": {"type": "number"}}}},
    "romeo.HandState": {
        "type": "object", "title": "romeo.HandState",
        "description": "A hand reading: measured aperture (0 closed, 1 open), whether it holds an object, or both.",
        "properties": {"stamp": {"type": "number"}, "joint": {"type": "string"},
                       "aperture": {"type": "number"}, "holding": {"type": "boolean"}}},
}


class RecordingError(RomeoError, OSError):
    """A recording could not be written or read."""


@dataclass
class RecorderStats:
    written: int = 0
    dropped: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class _Serialized:
    """A protobuf message already serialised: its class (for the channel's schema) and its bytes."""

    type: type
    data: bytes


def _with_bytes_field(msg, number: int, payload) -> _Serialized:
    """``msg`` serialised, with a length-delimited field ``number`` holding ``payload`` appended.

    Why not ``msg.data = payload``: protobuf copies a 1-2 MB image twice more (into the message,
    then into its serialisation), under the GIL, which the control loop's backend needs back.
    For a VGA RGB-D frame this takes 0.18 ms instead of 0.61. Protobuf's wire format lets a
    field follow the others, so any parser reads the very same message.
    """
    n, varint = len(payload), bytearray()
    while True:
        low, n = n & 0x7F, n >> 7
        varint.append(low | (0x80 if n else 0))
        if not n:
            break
    return _Serialized(type(msg), b"".join((msg.SerializeToString(), bytes([number << 3 | 2]), varint, payload)))


def _stamp(t: float):
    from google.protobuf.timestamp_pb2 import Timestamp

    ts = Timestamp()
    ns = max(0, round(t * 1e9))
    ts.seconds, ts.nanos = divmod(ns, 1_000_000_000)
    return ts


# what the writer thread's encoders import: ``_import_encoders`` loads them on the caller's thread
ENCODER_MODULES = ("google.protobuf.timestamp_pb2", "mcap_protobuf.schema", *(
    f"foxglove_schemas_protobuf.{m}_pb2" for m in (
        "CameraCalibration", "RawImage", "JointState", "JointStates", "FrameTransform", "Quaternion", "Vector3",
        "ArrowPrimitive", "Color", "Pose", "SceneEntity", "SceneUpdate", "SpherePrimitive", "Log")))


def _import_encoders() -> None:
    """Import the protobuf encoders now, before the writer thread needs them.

    An import reads dozens of files, and a thread re-takes the GIL after each
    read only when the control loop lets go of it. Left to the writer thread,
    the first message's import took longer than a 4 s PyBullet run (1.1 s of
    wall time), which wrote nothing, so a SIGKILL then lost the whole file
    (5 of 8 such runs, measured), not the last second.
    """
    import importlib

    for name in ENCODER_MODULES:
        importlib.import_module(name)


class Recorder(EventSink):
    """``log_*`` from any thread; ``close()`` at the end (or use it as a context manager)."""

    def __init__(self, path: str | Path, metadata: dict[str, Any] | None = None,
                 chunk_bytes: int = CHUNK_BYTES, queue_size: int = QUEUE_SIZE, depth_encoding: str = "32FC1",
                 queued_frames: int = QUEUED_FRAMES, compression: str = "zstd") -> None:
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._f = self.path.open("wb")
        except OSError as e:
            raise RecordingError(f"cannot write the recording {self.path}: {e.strerror}") from None
        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in kinds:
            raise RecordingError(f"compression must be one of {', '.join(kinds)}, not {compression!r}")
        self._writer = McapWriter(self._f, chunk_size=chunk_bytes, compression=kinds[compression],
                                  enable_crcs=True)
        self._writer.start(profile="", library="romeo_sdk")
        self._channels: dict[str, int] = {}
        meta = {k: (v if isinstance(v, str) else json.dumps(v, default=str)) for k, v in (metadata or {}).items()}
        self._writer.add_metadata("romeo", meta)  # first, so a file cut short still says what it is
        if depth_encoding not in ("16UC1", "32FC1"):
            raise RecordingError(f"depth encoding must be 16UC1 (mm) or 32FC1 (m), not {depth_encoding!r}")
        self.depth_encoding = depth_encoding
        self.stats = RecorderStats()
        self._q: queue.Queue = queue.Queue(maxsize=queue_size)
        self.queued_frames = queued_frames
        self._frames_queued = 0
        self._lock = threading.Lock()
        self._closed = False
        _import_encoders()
        self._thread = threading.Thread(target=self._run, name="romeo-recorder", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- enqueue
    def _put(self, kind: str, *payload) -> bool:
        if self._closed:
            return False
        try:
            self._q.put_nowait((kind, payload))
            return True
        except queue.Full:
            self.stats.dropped += 1
            return False

    def log_rgbd(self, frame, camera: str = "camera", resolution: str = "") -> None:
        with self._lock:
            if self._frames_queued >= self.queued_frames:
                self.stats.dropped += 1
                return
            self._frames_queued += 1
        if not self._put("rgbd", frame, camera, resolution):
            with self._lock:
                self._frames_queued -= 1

    def log_joints(self, state, topic: str = "/joint_states") -> None:
        self._put("joints", tuple(state.names), np.asarray(state.position, float).copy(),
                  np.asarray(state.velocity, float).copy(), float(state.stamp), topic)

    def log_command(self, part: str, names, values, stamp: float, kind: str = "velocity") -> None:
        self._put("command", part, tuple(names), np.asarray(values, float).copy(), float(stamp), kind)

    def log_transform(self, parent: str, child: str, T: np.ndarray, stamp: float) -> None:
        self._put("tf", parent, child, np.asarray(T, float).copy(), float(stamp))

    def log_event(self, text: str, stamp: float, level: str = "INFO", name: str = "romeo") -> None:
        self._put("log", text, float(stamp), level, name)

    def log_handle_marker(self, T_base_handle: np.ndarray, length: float, stamp: float) -> None:
        """A scene marker for a handle estimate: an arrow from the axis along the lever."""
        self._put("marker", np.asarray(T_base_handle, float).copy(), float(length), float(stamp))

    def log_hand(self, joint: str, stamp: float, aperture: float | None = None, holding: bool | None = None) -> None:
        """A hand reading: its aperture, whether it holds something, or both."""
        self._put("hand", joint, float(stamp), None if aperture is None else float(aperture),
                  None if holding is None else bool(holding))

    def add_metadata(self, name: str, data: dict[str, Any]) -> None:
        """A metadata record (strings; other values as JSON), e.g. the app and its configuration."""
        self._put("meta", name, {k: (v if isinstance(v, str) else json.dumps(v, default=str))
                                 for k, v in data.items()})

    # ----------------------------------------------------------------- write
    def _run(self) -> None:
        chunk_start = None
        while True:
            item = self._q.get()
            if item is None:
                return
            kind, payload = item
            if kind == "rgbd":
                with self._lock:
                    self._frames_queued -= 1
            try:
                if kind == "meta":
                    self._writer.add_metadata(*payload)
                    continue
                for topic, msg, t in getattr(self, f"_encode_{kind}")(*payload):
                    self._write(topic, msg, t)
                    self.stats.written += 1
                    self.stats.per_topic[topic] = self.stats.per_topic.get(topic, 0) + 1
                    chunk_start = t if chunk_start is None else chunk_start
                    if t - chunk_start >= CHUNK_SECONDS:  # a quiet run's chunk still closes every second
                        self._cut_chunk()
                        chunk_start = None
            except Exception:  # one bad message must not end the recording
                self.stats.dropped += 1

    def _cut_chunk(self) -> None:
        """Close the open chunk and hand it to the OS, so a SIGKILL loses at most about a second.

        The size bound alone would hold a joint-state-only run's chunk for minutes.
        """
        self._writer.flush()

    def _write(self, topic: str, msg, t: float) -> None:
        """Protobuf messages on Foxglove schemas; dicts as JSON on the romeo schemas (exact floats:
        Python's JSON writes a float's shortest repr, which reads back bit for bit)."""
        ns = round(t * 1e9)
        if isinstance(msg, tuple):  # (schema name, dict)
            schema, body = msg
            cid = self._channels.get(topic)
            if cid is None:
                sid = self._writer.register_schema(schema, "jsonschema", json.dumps(JSON_SCHEMAS[schema]).encode())
                cid = self._channels[topic] = self._writer.register_channel(topic, "json", sid)
            data = json.dumps(body, separators=(",", ":")).encode()
        else:
            serialized = msg if isinstance(msg, _Serialized) else _Serialized(type(msg), msg.SerializeToString())
            cid = self._channels.get(topic)
            if cid is None:
                from mcap_protobuf.schema import register_schema

                sid = register_schema(self._writer, serialized.type)
                cid = self._channels[topic] = self._writer.register_channel(topic, "protobuf", sid)
            data = serialized.data
        self._writer.add_message(channel_id=cid, log_time=ns, data=data, publish_time=ns)

    def _encode_rgbd(self, frame, camera: str, resolution: str):
        from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
        from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

        k, t, fid = frame.intrinsics, frame.stamp, f"{camera}_optical"
        data = RawImage.DESCRIPTOR.fields_by_name["data"].number

        def image(encoding: str, bpp: int, pixels: np.ndarray) -> _Serialized:
            head = RawImage(timestamp=_stamp(t), frame_id=fid, width=k.width, height=k.height, encoding=encoding,
                            step=bpp * k.width)
            return _with_bytes_field(head, data, memoryview(pixels).cast("B"))

        rgb = image("rgb8", 3, np.ascontiguousarray(frame.rgb, np.uint8))
        if self.depth_encoding == "32FC1":  # metres as captured, NaN = invalid: no conversion pass
            depth = image("32FC1", 4, np.ascontiguousarray(frame.depth, "<f4"))
        else:
            mm = np.nan_to_num(frame.depth * 1000.0, nan=0.0)
            depth = image("16UC1", 2, np.clip(np.round(mm), 0, 65535).astype("<u2"))
        cal = CameraCalibration(timestamp=_stamp(t), frame_id=fid, width=k.width, height=k.height,
                                distortion_model="plumb_bob", D=[0.0] * 5, K=k.K.reshape(-1).tolist(),
                                R=np.eye(3).reshape(-1).tolist(),
                                P=np.hstack([k.K, np.zeros((3, 1))]).reshape(-1).tolist())
        yield f"/{camera}/rgb", rgb, t
        yield f"/{camera}/depth", depth, t
        yield f"/{camera}/calibration", cal, t
        # what a replay needs bit for bit and Foxglove's schemas cannot carry (exact pose, ranges, id)
        yield f"/{camera}/frame_info", ("romeo.FrameInfo", {
            "stamp": float(t), "frame_id": int(frame.frame_id), "resolution": resolution,
            "intrinsics": {"width": int(k.width), "height": int(k.height), "fx": k.fx, "fy": k.fy, "cx": k.cx,
                           "cy": k.cy, "min_range": k.min_range, "max_range": k.max_range},
            "T_base_camera": np.asarray(frame.T_base_camera, float).reshape(-1).tolist()}), t
        yield from self._encode_tf("base_link", fid, frame.T_base_camera, t)

    def _encode_joints(self, names, q, v, t, topic):
        from foxglove_schemas_protobuf.JointState_pb2 import JointState
        from foxglove_schemas_protobuf.JointStates_pb2 import JointStates

        msg = JointStates(timestamp=_stamp(t), joints=[
            JointState(name=n, position=float(a), velocity=float(b)) for n, a, b in zip(names, q, v, strict=True)])
        yield topic, msg, t

    def _encode_command(self, part, names, values, t, kind):
        from foxglove_schemas_protobuf.JointState_pb2 import JointState
        from foxglove_schemas_protobuf.JointStates_pb2 import JointStates

        field = "velocity" if kind == "velocity" else "position"
        msg = JointStates(timestamp=_stamp(t), joints=[JointState(name=n, **{field: float(x)})
                                                       for n, x in zip(names, values, strict=True)])
        yield f"/commands/{part}", msg, t

    def _encode_tf(self, parent, child, T, t):
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
        from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
        from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

        from romeo_sdk.geometry import R_to_quat

        q = R_to_quat(T[:3, :3])
        msg = FrameTransform(timestamp=_stamp(t), parent_frame_id=parent, child_frame_id=child,
                             translation=Vector3(x=T[0, 3], y=T[1, 3], z=T[2, 3]),
                             rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
        yield "/tf", msg, t

    def _encode_marker(self, T, length, t):
        from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
        from foxglove_schemas_protobuf.Color_pb2 import Color
        from foxglove_schemas_protobuf.Pose_pb2 import Pose
        from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
        from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
        from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
        from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

        from romeo_sdk.geometry import R_to_quat

        q = R_to_quat(T[:3, :3])
        pose = Pose(position=Vector3(x=T[0, 3], y=T[1, 3], z=T[2, 3]),
                    orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
        orange = Color(r=1.0, g=0.55, b=0.0, a=0.9)
        entity = SceneEntity(timestamp=_stamp(t), frame_id="base_link", id="handle_estimate",
                             arrows=[ArrowPrimitive(pose=pose, shaft_length=max(0.01, 0.8 * length),
                                                    shaft_diameter=0.012, head_length=max(0.005, 0.2 * length),
                                                    head_diameter=0.025, color=orange)],
                             spheres=[SpherePrimitive(pose=pose, size=Vector3(x=0.02, y=0.02, z=0.02),
                                                      color=orange)])
        yield "/markers", SceneUpdate(entities=[entity]), t

    def _encode_hand(self, joint, t, aperture, holding):
        body = {"stamp": t, "joint": joint}
        if aperture is not None:
            body["aperture"] = aperture
        if holding is not None:
            body["holding"] = holding
        yield "/hands", ("romeo.HandState", body), t

    def _encode_log(self, text, t, level, name):
        from foxglove_schemas_protobuf.Log_pb2 import Log

        levels = {"DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}
        yield "/log", Log(timestamp=_stamp(t), level=levels.get(level, 2), message=text, name=name), t

    # ----------------------------------------------------------------- close
    def close(self) -> RecorderStats:
        if self._closed:
            return self.stats
        self._closed = True
        self._q.put(None)
        self._thread.join(timeout=30)
        self._writer.add_metadata("romeo.stats", {"written_messages": str(self.stats.written),
                                                  "dropped_messages": str(self.stats.dropped)})
        self._writer.finish()
        self._f.close()
        return self.stats

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
