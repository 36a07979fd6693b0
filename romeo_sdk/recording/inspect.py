"""Reading a recording back: a summary that survives crashes and refuses garbage clearly.

A complete file has a summary section (channels, schemas, counts). A file cut
short by SIGKILL has none: it is then streamed record by record, with CRCs
checked, up to the last complete chunk, and the summary says what was
recovered; a damaged chunk is skipped and the summary says which log times it
held. Metadata that makes no sense is shown, with why (``metadata_problem``),
rather than refused: inspecting a damaged file is how one finds what is wrong
with it. Nothing is unpickled or evaluated; a recording is untrusted input.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from romeo_sdk.recording.reader import RecordStream, check_metadata
from romeo_sdk.recording.recorder import RecordingError


@dataclass
class RecordingSummary:
    path: str
    bytes: int
    complete: bool  # the file has its footer and summary
    channels: dict[str, dict] = field(default_factory=dict)  # topic -> {schema, encoding, messages}
    messages: int = 0
    start_s: float | None = None
    end_s: float | None = None
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    recovered_note: str = ""
    metadata_problem: str = ""  # why the metadata makes no sense ("" when it does): a replay refuses it

    @property
    def duration_s(self) -> float:
        return 0.0 if self.start_s is None or self.end_s is None else self.end_s - self.start_s

    def dropped(self) -> int | None:
        stats = self.metadata.get("romeo.stats", {})
        return int(stats["dropped_messages"]) if "dropped_messages" in stats else None

    def to_dict(self) -> dict:
        return {"path": self.path, "bytes": self.bytes, "complete": self.complete, "messages": self.messages,
                "start_s": self.start_s, "end_s": self.end_s, "duration_s": self.duration_s,
                "channels": self.channels, "metadata": self.metadata, "dropped_messages": self.dropped(),
                "recovered_note": self.recovered_note, "metadata_problem": self.metadata_problem}


def summarize(path: str | Path) -> RecordingSummary:
    """Summary of an MCAP file, complete or cut short; RecordingError if it is not one."""
    from mcap.records import Channel, Message, Metadata, Schema

    stream = RecordStream(path)
    out = RecordingSummary(str(stream.path), stream.size, complete=False)
    schemas: dict[int, tuple[str, str]] = {}
    chans: dict[int, tuple[str, str, str]] = {}
    counts: dict[int, int] = {}
    for rec in stream:
        if isinstance(rec, Schema):
            schemas[rec.id] = (rec.name, rec.encoding)
        elif isinstance(rec, Channel):
            chans[rec.id] = (rec.topic, schemas.get(rec.schema_id, ("?", "?"))[0], rec.message_encoding)
        elif isinstance(rec, Message):
            counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
            t = rec.log_time / 1e9
            out.start_s = t if out.start_s is None else min(out.start_s, t)
            out.end_s = t if out.end_s is None else max(out.end_s, t)
        elif isinstance(rec, Metadata):
            out.metadata[rec.name] = dict(rec.metadata)
    out.complete, out.recovered_note = stream.complete, stream.note
    for cid, (topic, schema, enc) in chans.items():
        out.channels[topic] = {"schema": schema, "encoding": enc, "messages": counts.get(cid, 0)}
    out.messages = sum(counts.values())
    if not out.channels and not out.complete:
        raise RecordingError(f"{stream.path}: nothing readable ({out.recovered_note})")
    try:
        check_metadata(out.metadata, stream.path)
    except RecordingError as e:
        out.metadata_problem = str(e)
    return out


def render(s: RecordingSummary) -> str:
    lines = [f"{s.path}: {s.bytes / 1e6:.1f} MB, {'complete' if s.complete else 'INCOMPLETE'}, "
             f"{s.messages} messages over {s.duration_s:.2f} s"]
    if s.recovered_note:
        lines.append(f"  recovered: {s.recovered_note}")
    if s.metadata_problem:
        lines.append(f"  METADATA REFUSED: {s.metadata_problem}")
    width = max((len(t) for t in s.channels), default=5)
    for topic, c in sorted(s.channels.items()):
        lines.append(f"  {topic:<{width}}  {c['schema']:<26} {c['encoding']:<9} {c['messages']:>7}")
    for name, md in s.metadata.items():
        for k, v in md.items():
            lines.append(f"  [{name}] {k} = {v if len(v) < 100 else v[:97] + '...'}")
    d = s.dropped()
    lines.append(f"  dropped by the recorder: {'unknown (no end-of-run statistics)' if d is None else d}")
    return "\n".join(lines)
