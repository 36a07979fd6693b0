"""Walking an MCAP file record by record, and salvaging what a damaged one still holds.

Why not mcap's ``StreamReader`` alone: it stops at the first broken record, so
one flipped bit in the first chunk of a 20 s recording lost all of it. MCAP
chunks are independent (each has a CRC of its own) and a finished file's
summary indexes them (``ChunkIndex``: offset, length, message times) under a
CRC of its own, so a damaged chunk is skipped and the rest kept. A file without
a usable summary (a run killed mid-way, a damaged footer) is scanned forward
for the next chunk record whose CRC checks out.

An intact file yields the very records ``StreamReader`` yields, in the same
order: they are parsed by mcap's own record classes and a chunk is opened by
its ``breakup_chunk``. Only what happens after damage differs.

Every length read from the file is checked against the bytes left in it and
``RECORD_LIMIT`` before anything is read, a zstd or lz4 chunk's size against
its frame header's, and every loop moves forward through a file whose size is
known, so a damaged file costs at most a few reads of it.
"""

from __future__ import annotations

import functools
import os
import stat
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

from romeo_sdk.file_kinds import file_kind, pseudo_file_system
from romeo_sdk.recording.recorder import RecordingError

MAGIC = b"\x89MCAP0\r\n"
RECORD_LIMIT = 512 * 1024 * 1024  # a corrupted length field must not make us allocate the moon
SCAN_BLOCK = 1 << 20  # bytes searched at a time for the next chunk
_HEAD = 9  # opcode, length
_FOOTER_TAIL = _HEAD + 20 + len(MAGIC)  # the footer record and the closing magic
_CHUNK_HEAD = 8 + 8 + 8 + 4 + 4  # message times, uncompressed size and CRC, compression name's length
_COMPRESSIONS = ("", "zstd", "lz4")
CHUNK, METADATA, FOOTER, DATA_END, MESSAGE = 0x06, 0x0C, 0x02, 0x0F, 0x05


def open_recording(path: Path) -> tuple[BinaryIO, int]:
    """``path`` open for reading, with its size; RecordingError saying what it is when it is no file.

    Why ``O_NONBLOCK`` and ``fstat``: opening a FIFO for reading waits for a writer, maybe forever;
    opened without waiting, it is refused by what the open file is (not what the path named a moment
    before). /proc files say they are regular, of 0 bytes; they are refused by their file system.
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise RecordingError(f"recording not found: {path}") from None
    except OSError as e:
        raise RecordingError(f"cannot open the recording {path}: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        what = _what_it_is(st)
        if what:
            raise RecordingError(f"{path} {what}, not a recording: give the path of an .mcap file")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb"), st.st_size
    except BaseException:
        os.close(fd)
        raise


def _what_it_is(st: os.stat_result) -> str:
    """Why a file is no recording, by what it is ("" for a regular file with contents)."""
    if stat.S_ISDIR(st.st_mode):
        return "is a directory"
    kind = file_kind(st.st_mode)
    if kind is not None:
        return f"is not a regular file ({kind})"
    pseudo = pseudo_file_system(st)
    if pseudo is not None:
        return f"is not a regular file (a file of {pseudo}, which the kernel makes up as it is read)"
    return "is empty (0 bytes)" if st.st_size == 0 else ""


@dataclass(frozen=True)
class LostSpan:
    """A stretch of the file that could not be read, and the log times (ns) of the messages it held.

    ``start_ns`` / ``end_ns`` are None where nothing readable bounds it (the file's start or end);
    ``chunks`` is how many chunks it held, when the file's summary says.
    """

    start_ns: int | None
    end_ns: int | None
    chunks: int | None
    first_byte: int
    end_byte: int

    def describe(self) -> str:
        """The log times lost, as a note says them ("0.250-0.500 s", "after 2.000 s"; "" for all)."""
        a, b = self.start_ns, self.end_ns
        if a is None and b is None:
            return ""
        if a is None:
            return f"up to {b / 1e9:.3f} s"
        if b is None:
            return f"after {a / 1e9:.3f} s"
        return f"{a / 1e9:.3f} s" if a == b else f"{a / 1e9:.3f}-{b / 1e9:.3f} s"


@dataclass
class _Index:
    """What a finished file's summary says, once its CRC checks out."""

    start: int  # where the summary section begins
    records: list[Any]  # its Schema and Channel records (a lost chunk may have held the only other copy)
    chunks: list[Any]  # ChunkIndex, in file order
    metadata: list[Any]  # MetadataIndex
    at: dict[int, tuple[int, int]]  # offset -> (opcode, whole record length) of every chunk and metadata record
    sizes: dict[int, int]  # offset -> a chunk's uncompressed size


@functools.cache
def _readers() -> dict[int, Any]:
    from mcap import records as r

    return {0x01: r.Header.read, 0x02: r.Footer.read, 0x03: r.Schema.read, 0x04: r.Channel.read,
            0x07: r.MessageIndex.read, 0x08: r.ChunkIndex.read, 0x09: r.Attachment.read,
            0x0A: r.AttachmentIndex.read, 0x0B: r.Statistics.read, 0x0C: r.Metadata.read,
            0x0D: r.MetadataIndex.read, 0x0E: r.SummaryOffset.read, 0x0F: r.DataEnd.read}


def parse_record(opcode: int, body: bytes, strict: bool = False, size: int | None = None) -> list[Any]:
    """The records one record's bytes hold (a chunk's messages, schemas and channels), or an exception.

    ``strict`` (after damage, where nothing vouches for the position): only known records, each
    filling its length exactly, so garbage that happens to frame like a record is not believed.
    ``size``: a chunk's uncompressed size as the summary's index says it (it has a CRC, the chunk's
    header has none).
    """
    from mcap.data_stream import ReadDataStream
    from mcap.records import Message

    if opcode == CHUNK:
        return open_chunk(body, strict, size)
    stream = ReadDataStream(BytesIO(body))
    if opcode == MESSAGE:
        if strict:
            raise ValueError("a message outside a chunk cannot be checked")
        return [Message.read(stream, len(body))]
    reader = _readers().get(opcode)
    if reader is None:
        if strict:
            raise ValueError(f"unknown record opcode {opcode:#04x}")
        return []  # a record of a later MCAP version: skipped, as the format says
    rec = reader(stream)
    if strict and stream.count != len(body):
        raise ValueError("the record does not fill its length")
    return [rec]


def open_chunk(body: bytes, strict: bool = False, size: int | None = None) -> list[Any]:
    """A chunk record's contents, its sizes checked before anything is decompressed, its CRC after.

    Why the sizes must agree: a decompressor allocates what the frame's header announces, which no CRC
    covers; one flipped bit there asked for gigabytes.
    """
    from mcap.records import Chunk
    from mcap.stream_reader import breakup_chunk

    start, end, said, crc, name_len = struct.unpack_from("<QQQII", body)
    size = said if size is None else size
    if name_len > 8:
        raise ValueError("no compression has a name that long")
    compression = body[_CHUNK_HEAD:_CHUNK_HEAD + name_len].decode()
    (data_len,) = struct.unpack_from("<Q", body, _CHUNK_HEAD + name_len)
    data_at = _CHUNK_HEAD + name_len + 8
    room = len(body) - data_at
    if compression not in _COMPRESSIONS or data_len > room or (strict and data_len != room):
        raise ValueError("the chunk's header disagrees with its length")
    if size > RECORD_LIMIT or (strict and crc == 0):
        raise ValueError("the chunk's size is out of bounds or it has no CRC to check")
    data = body[data_at:data_at + data_len]
    claimed = _frame_size(compression, data)
    if claimed is not None and claimed != size:
        raise ValueError(f"the chunk says {size} bytes, its {compression} frame {claimed}")
    chunk = Chunk(compression=compression, data=data, message_start_time=start, message_end_time=end,
                  uncompressed_crc=crc, uncompressed_size=size)
    return breakup_chunk(chunk, validate_crc=True)


def _frame_size(compression: str, data: bytes) -> int | None:
    """The size a compressed frame's own header announces (what the decompressor would allocate)."""
    if compression == "zstd":
        import zstandard

        n = zstandard.frame_content_size(data)
        return None if n < 0 else n
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.get_frame_info(data)["content_size"] or None
    return len(data)


class McapWalk:
    """The records of an open MCAP file in order, damaged stretches skipped; then what was lost.

    After ``records()`` is exhausted: ``complete`` (footer reached, nothing damaged), ``lost``
    (the stretches skipped) and ``note()`` (what was lost, in a sentence).
    """

    def __init__(self, f: BinaryIO, size: int, path: Path) -> None:
        self.f, self.size, self.path = f, size, path
        self.complete = False
        self.lost: list[LostSpan] = []
        self.problems: list[str] = []
        self._reached_footer = False
        self._data_end_read = False  # every chunk of the data section was walked past
        self._tail_damaged = False  # and what follows it is damaged
        self._scan_budget = 4 * size + (64 << 20)  # bytes the search for chunks may read as candidates
        self._chunks: list[tuple[int, int | None, int | None]] = []  # (offset, first ns, last ns) of chunks read
        self._metadata_read: set[int] = set()
        self._damage: list[tuple[int, int | None]] = []  # byte ranges skipped (to None: to the end)
        self.index = self._read_index()

    def _read(self, at: int, n: int) -> bytes:
        try:
            self.f.seek(at)
            return self.f.read(n)
        except OSError as e:
            raise RecordingError(f"cannot read {self.path} at byte {at}: {e.strerror}") from None

    def records(self) -> Iterator[Any]:
        pos, crc, contiguous = len(MAGIC), zlib.crc32(MAGIC), True
        while pos < self.size:  # every pass moves forward, by 9 bytes or more
            strict = not contiguous and (self.index is None or pos not in self.index.at)
            framed = self._frame(pos)
            recs = self._parse(framed, strict, pos) if framed is not None else None
            if recs is None:
                nxt = self._skip_damage(pos, framed)
                if contiguous and self.index is not None:
                    yield from self.index.records  # the channels a lost chunk may have defined
                contiguous = False
                if nxt is None:
                    return
                pos = nxt
                continue
            opcode, head, body = framed
            if contiguous:
                if opcode == DATA_END and recs[0].data_section_crc not in (0, crc):
                    self.problems.append("the data section's CRC does not match: a record outside the chunks "
                                         "(metadata or an index) is damaged; the chunks passed their own CRCs")
                crc = zlib.crc32(body, zlib.crc32(head, crc))
            self._note_read(pos, opcode, recs)
            self._data_end_read = self._data_end_read or opcode == DATA_END
            yield from recs
            pos += _HEAD + len(body)
            if opcode == FOOTER:
                if self._read(pos, len(MAGIC)) != MAGIC:
                    self.problems.append("the file does not end with MCAP's magic after its footer")
                self._reached_footer = True
                self.complete = not self._damage and not self.problems
                return

    def _frame(self, pos: int) -> tuple[int, bytes, bytes] | None:
        """(opcode, header bytes, body) of the record at ``pos``, if its length fits in the file."""
        head = self._read(pos, _HEAD)
        if len(head) < _HEAD:
            return None
        opcode, length = struct.unpack("<BQ", head)
        known = self.index.at.get(pos) if self.index is not None else None
        if known is not None and (opcode, length + _HEAD) != known:  # the index has a CRC, this header none
            self.problems.append(f"the header of the record at byte {pos} is damaged; the summary's index "
                                 "says what it is")
            opcode, length = known[0], known[1] - _HEAD
        if length > RECORD_LIMIT or pos + _HEAD + length > self.size:
            return None
        body = self._read(pos + _HEAD, length)
        return (opcode, head, body) if len(body) == length else None

    def _parse(self, framed: tuple[int, bytes, bytes], strict: bool, pos: int = -1) -> list[Any] | None:
        opcode, _, body = framed
        size = self.index.sizes.get(pos) if self.index is not None else None
        try:
            recs = parse_record(opcode, body, strict, size)
        except Exception:  # damaged: any parse or decompression error, a CRC that disagrees
            return None
        if size is not None and struct.unpack_from("<Q", body, 16)[0] != size:
            self.problems.append(f"the header of the chunk at byte {pos} is damaged (its size); the summary's "
                                 "index says what it is")
        return recs

    def _note_read(self, pos: int, opcode: int, recs: list[Any]) -> None:
        if opcode == CHUNK:
            times = [r.log_time for r in recs if hasattr(r, "log_time")]
            self._chunks.append((pos, min(times, default=None), max(times, default=None)))
        elif opcode == METADATA:
            self._metadata_read.add(pos)

    def _skip_damage(self, pos: int, framed: tuple[int, bytes, bytes] | None) -> int | None:
        """Where reading goes on after damage at ``pos`` (None: nowhere), with what was skipped noted."""
        nxt = self._resync(pos, framed)
        whole = framed is not None and nxt == pos + _HEAD + len(framed[2])  # just the one record skipped
        if self.index is not None and pos in self.index.at:  # a record the summary names: the note says what
            self._damage.append((pos, nxt))
        elif (self.index is not None and nxt is not None) or (whole and framed[0] != CHUNK):
            what = f"a{'n' * (_kind(framed[0])[0] in 'aeiou')} {_kind(framed[0])} record" if whole else "a record"
            self.problems.append(f"{what} at byte {pos} is damaged and was skipped (no chunk was in it)")
        elif nxt is None and self._data_end_read:
            self._tail_damaged = True
            self.problems.append(f"what follows the data section is damaged from byte {pos} (the summary or the "
                                 "footer); every chunk was read")
        else:
            self._damage.append((pos, nxt))
        return nxt

    def _resync(self, pos: int, framed: tuple[int, bytes, bytes] | None) -> int | None:
        """Where reading can go on after damage at ``pos``: the next indexed record, the record after a
        damaged one whose length looks right, or the next chunk a scan finds."""
        if self.index is not None:
            later = [o for o in self.index.at if o > pos]
            if later:
                return min(later)
            return self.index.start if self.index.start > pos else None
        if framed is not None:  # the record frames: is it the only bad one? The record after it says
            end = pos + _HEAD + len(framed[2])
            after = self._frame(end) if end < self.size else None
            if after is not None and self._parse(after, strict=True) is not None:
                return end
        return self._scan(pos + 1)

    def _scan(self, start: int) -> int | None:
        """The next offset from ``start`` where a whole chunk record begins whose CRC checks out."""
        block_at = start
        while block_at < self.size:  # one block further each pass
            block = self._read(block_at, SCAN_BLOCK + _HEAD)
            i = block.find(b"\x06")
            while 0 <= i < SCAN_BLOCK and i + _HEAD <= len(block):
                (length,) = struct.unpack_from("<Q", block, i + 1)
                at = block_at + i
                if _CHUNK_HEAD + 8 <= length <= min(RECORD_LIMIT, self.size - at - _HEAD) and self._chunk_at(at):
                    return at
                i = block.find(b"\x06", i + 1)
            block_at += SCAN_BLOCK
        return None

    def _chunk_at(self, at: int) -> bool:
        head = self._read(at + _HEAD, _CHUNK_HEAD)  # cheap checks before the whole record is read
        if len(head) < _CHUNK_HEAD:
            return False
        size, crc, name_len = struct.unpack_from("<QII", head, 16)
        if crc == 0 or name_len > 8 or size > RECORD_LIMIT:
            return False
        (length,) = struct.unpack("<Q", self._read(at + 1, 8))
        self._scan_budget -= length
        if self._scan_budget < 0:  # a file of fake chunk headers: the search ends, not the machine
            gave_up = "the search for the next good chunk gave up (it had read 4 times the file in candidates)"
            if gave_up not in self.problems:
                self.problems.append(gave_up)
            return False
        framed = self._frame(at)
        return framed is not None and self._parse(framed, strict=True) is not None

    def _read_index(self) -> _Index | None:
        """The summary, if the file ends with a footer and the summary's CRC checks out; else None."""
        if self.size < 2 * len(MAGIC) + _FOOTER_TAIL:
            return None
        footer_at = self.size - _FOOTER_TAIL
        tail = self._read(footer_at, _FOOTER_TAIL)
        opcode, length, start, _offsets, crc = struct.unpack_from("<BQQQI", tail)
        if tail[-len(MAGIC):] != MAGIC or opcode != FOOTER or length != 20:
            return None
        if not len(MAGIC) < start < footer_at or footer_at - start > RECORD_LIMIT:
            return None
        body = self._read(start, footer_at - start)
        if crc != 0 and zlib.crc32(tail[:_HEAD + 16], zlib.crc32(body)) != crc:
            self.problems.append("the file's summary is damaged (its CRC does not match)")
            return None
        try:
            return _parse_index(start, body)
        except Exception:  # a summary without a CRC that does not parse: as good as none
            return None

    def note(self) -> str:
        """What was lost and why, in a sentence ("" for an intact file)."""
        parts = self._lost_parts()
        cut = bool(self._damage) and self._damage[-1][1] is None
        if not self._reached_footer and not cut and not self._tail_damaged:
            if not parts and not self.problems:
                return "the file has no footer (the run did not finish); everything in it was recovered"
            parts.append("the file has no footer (the run did not finish)")
        parts += self.problems
        return "; ".join(parts) + "; everything else was recovered" if parts else ""

    def _lost_parts(self) -> list[str]:
        self.lost = self._lost_spans()
        cut = bool(self._damage) and self._damage[-1][1] is None and self.index is None
        mid = self.lost[:-1] if cut else self.lost
        parts = []
        if mid and self.index is not None:
            parts.append(f"{sum(s.chunks or 0 for s in mid)} of {len(self.index.chunks)} chunks are damaged and "
                         f"were skipped ({_lost_times(mid)})")
        elif mid:
            parts += [f"bytes {s.first_byte}-{s.end_byte} are damaged and were skipped ({_lost_times([s])})"
                      for s in mid]
        if cut:
            parts.append(f"the file ends or breaks at byte {self.lost[-1].first_byte} of {self.size} and nothing "
                         f"after it could be read ({_lost_times(self.lost[-1:])})")
        if self.index is not None:
            names = [m.name for m in self.index.metadata if m.offset not in self._metadata_read]
            if names:
                many = len(names) > 1
                parts.append(f"the metadata record{'s' * many} {', '.join(names)} {'are' if many else 'is'} "
                             f"damaged and {'were' if many else 'was'} skipped")
        return parts

    def _lost_spans(self) -> list[LostSpan]:
        """The stretches skipped: by the summary's chunk index if there is one, else between chunks read."""
        if self.index is not None:
            read = {c[0] for c in self._chunks}
            spans: list[LostSpan] = []
            prev = -2
            for k, c in enumerate(self.index.chunks):
                if c.chunk_start_offset in read:
                    continue
                end = c.chunk_start_offset + c.chunk_length
                if prev == k - 1:  # the one before was lost too: one span
                    s = spans[-1]
                    spans[-1] = LostSpan(s.start_ns, c.message_end_time, (s.chunks or 0) + 1, s.first_byte, end)
                else:
                    spans.append(LostSpan(c.message_start_time, c.message_end_time, 1, c.chunk_start_offset, end))
                prev = k
            return spans
        out = []
        for first, nxt in self._damage:
            before = [c[2] for c in self._chunks if c[0] < first and c[2] is not None]
            after = [c[1] for c in self._chunks if nxt is not None and c[0] >= nxt and c[1] is not None]
            out.append(LostSpan(max(before, default=None), min(after, default=None), None, first,
                                self.size if nxt is None else nxt))
        return out


def _lost_times(spans: list[LostSpan]) -> str:
    times = [s.describe() for s in spans]
    return f"log time {', '.join(times)} lost" if all(times) else "every message lost"


def _kind(opcode: int) -> str:
    from mcap.opcode import Opcode

    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return f"unknown (opcode {opcode:#04x})"


def _parse_index(start: int, body: bytes) -> _Index:
    from mcap.records import Channel, ChunkIndex, MetadataIndex, Schema

    out = _Index(start, [], [], [], {}, {})
    i = 0
    while i + _HEAD <= len(body):  # every pass moves forward, by 9 bytes or more
        opcode, length = struct.unpack_from("<BQ", body, i)
        part = body[i + _HEAD:i + _HEAD + length]
        if len(part) != length:
            raise ValueError("a summary record runs past the summary")
        for rec in parse_record(opcode, part):
            if isinstance(rec, Schema | Channel):
                out.records.append(rec)
            elif isinstance(rec, ChunkIndex):
                out.chunks.append(rec)
                out.at[rec.chunk_start_offset] = (CHUNK, rec.chunk_length)
                out.sizes[rec.chunk_start_offset] = rec.uncompressed_size
            elif isinstance(rec, MetadataIndex):
                out.metadata.append(rec)
                out.at[rec.offset] = (METADATA, rec.length)
        i += _HEAD + length
    if any(not len(MAGIC) <= o or o + n > start for o, (_, n) in out.at.items()):
        raise ValueError("the index points outside the data section")
    out.chunks.sort(key=lambda c: c.chunk_start_offset)
    return out
