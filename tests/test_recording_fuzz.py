"""Recordings under abuse: damaged chunks skipped and the rest kept, metadata refused when it makes no sense,
paths that are no file refused by what they are, and a reader that leaves the pipe early.

One short PyBullet run (3 s, chunks cut every 0.25 s: 13 chunks) is damaged 50 ways with a seeded
generator. What every chunk of the intact file holds comes from mcap's own reader, so the test can say
which messages a damaged file must still give back.
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
import traceback
import tracemalloc
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.cli.main import main
from romeo_sdk.errors import CommandError
from romeo_sdk.recording.inspect import summarize
from romeo_sdk.recording.reader import Recording, RecordStream
from romeo_sdk.recording.recorder import RecordingError
from tests.recorded_runs import record_arm_run

pytestmark = pytest.mark.xdist_group("recording_fuzz")
ROOT = Path(__file__).resolve().parents[1]
HANG_S = 30


@dataclass(frozen=True)
class Chunk:
    start: int  # byte offset of the chunk record
    end: int
    start_ns: int
    end_ns: int
    messages: tuple[tuple[int, int], ...]  # (channel id, log time) of each message, as mcap reads them
    defines: frozenset[int]  # the channels whose definition is in this chunk


@dataclass(frozen=True)
class Base:
    path: Path
    data: bytes
    chunks: tuple[Chunk, ...]
    topics: dict[int, str]
    summary_start: int


def _chunks_by_mcap(path: Path) -> tuple[tuple[Chunk, ...], dict[int, str], int]:
    from mcap.reader import make_reader
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    out = []
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
        for ci in summary.chunk_indexes:
            f.seek(ci.chunk_start_offset)
            chunk = next(iter(StreamReader(f, skip_magic=True, emit_chunks=True).records))
            recs = breakup_chunk(chunk, validate_crc=True)
            out.append(Chunk(ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, ci.message_start_time,
                             ci.message_end_time, tuple((m.channel_id, m.log_time) for m in recs
                                                        if isinstance(m, Message)),
                             frozenset(c.id for c in recs if isinstance(c, Channel))))
        f.seek(-37, os.SEEK_END)  # the footer: where the summary starts
        summary_start = struct.unpack("<BQQQI", f.read(29))[2]
    return tuple(out), {c.id: c.topic for c in summary.channels.values()}, summary_start


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Base:
    """Three seconds of arm, hand and camera, a chunk every 0.25 s of log time, an app named."""
    import romeo_sdk.recording.recorder as recorder

    path = tmp_path_factory.mktemp("fuzz") / "base.mcap"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(recorder, "CHUNK_SECONDS", 0.25)
        record_arm_run(path, ticks=300, camera_every=25, app="door_opening")
    chunks, topics, summary_start = _chunks_by_mcap(path)
    assert len(chunks) >= 10
    return Base(path, path.read_bytes(), chunks, topics, summary_start)


class HangError(Exception):
    pass


@contextmanager
def watchdog(seconds: float):
    """A load that takes longer fails the test instead of hanging it (SIGALRM breaks loops and waits alike)."""
    def ring(signum, frame):
        raise HangError(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@dataclass
class Outcome:
    kind: str  # whole, partial, refused or traceback
    text: str  # the note, the error or the traceback
    peak: int  # bytes, tracemalloc's peak during the load
    seconds: float
    recording: Recording | None = None


def load(path: Path) -> Outcome:
    tracemalloc.start()
    t0 = time.perf_counter()
    rec, kind = None, "traceback"
    try:
        with watchdog(HANG_S):
            rec = Recording.load(path)
        kind, text = ("whole" if rec.complete else "partial"), rec.note
    except RecordingError as e:
        kind, text = "refused", str(e)
    except Exception:  # a HangError too: what the test counts
        text = traceback.format_exc()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return Outcome(kind, text, peak, time.perf_counter() - t0, rec)


def counts(path: Path) -> Counter:
    """Messages per topic, as ``romeo inspect`` counts them."""
    return Counter({t: c["messages"] for t, c in summarize(path).channels.items() if c["messages"]})


def expected(base: Base, kept: list[int], with_summary: bool) -> Counter:
    """The messages of the chunks kept, less those whose channel only a lost chunk defined (no summary)."""
    defined = set(base.topics) if with_summary else set().union(*(base.chunks[i].defines for i in kept))
    return Counter(base.topics[c] for i in kept for c, _ in base.chunks[i].messages if c in defined)


def middle_of(chunk: Chunk) -> int:
    return (chunk.start + chunk.end) // 2  # inside the compressed data, far from the chunk's header


def flipped(data: bytes, positions, bit: int = 0) -> bytes:
    b = bytearray(data)
    for p in positions:
        b[int(p)] ^= 1 << bit
    return bytes(b)


def edited(data: bytes, key: str, value: str) -> bytes:
    """A metadata value replaced in place by one as long (the record's framing stays whole)."""
    k = key.encode()
    i = data.index(struct.pack("<I", len(k)) + k) + 4 + len(k)
    (n,) = struct.unpack_from("<I", data, i)
    assert len(value) == n, (key, n)
    return data[: i + 4] + value.encode() + data[i + 4 + n:]


def _zstd_size_field(data: bytes, chunk: Chunk) -> tuple[int, int]:
    """Where chunk's zstd frame announces its decompressed size, and how many bytes that field has."""
    at = chunk.start + 9 + 32 + 4 + 8  # record header, chunk header, "zstd", the data's length
    fhd = data[at + 4]
    single, did = (fhd >> 5) & 1, fhd & 3
    return at + 5 + (0 if single else 1) + (0, 1, 2, 4)[did], (1 if single else 0, 2, 4, 8)[fhd >> 6]


def damaged_files(base: Base) -> list[tuple[str, bytes, dict]]:
    """50 damaged copies: (what was done, bytes, what must come back)."""
    rng = np.random.default_rng(24)
    data, chunks, n = base.data, base.chunks, len(base.data)
    out = []
    for _ in range(11):  # bit flips anywhere
        out.append(("flips", flipped(data, rng.integers(8, n, rng.integers(1, 4)), int(rng.integers(8))), {}))
    for k in (0, 3, 6, 9, 11, len(chunks) - 1):  # one bad chunk, the summary whole: every other chunk comes back
        out.append((f"chunk {k} bad", flipped(data, [middle_of(chunks[k])], 3), {"bad": k, "summary": True}))
    for k in (1, 4, 7, 9):  # one bad chunk in a file cut before its summary: found by scanning for the next chunk
        cut = int(rng.integers(chunks[k + 1].end, base.summary_start))
        out.append((f"chunk {k} bad, cut at {cut}", flipped(data, [middle_of(chunks[k])], 5)[:cut],
                    {"bad": k, "cut": cut}))
    for cut in sorted(rng.integers(9, n, 10)):  # cut short anywhere: every whole chunk before the cut comes back
        out.append((f"cut at {cut}", data[:cut], {"cut": int(cut)}))
    for _ in range(10):  # zeroed ranges, 16 bytes to 4 kB
        a = int(rng.integers(8, n - 16))
        width = int(rng.integers(16, 4096))
        out.append((f"zeros at {a}+{width}", data[:a] + bytes(min(width, n - a)) + data[a + width:], {}))
    for key, value in (("clock_step", "-.005"), ("clock_step", "nan()"), ("robot", "../.."), ("seed", "x"),
                       ("dropped_messages", "-")):
        out.append((f"{key} edited to {value}", edited(data, key, value), {"names": key}))
    k = 5
    size_at = chunks[k].start + 9 + 16  # the chunk's uncompressed size
    lie = struct.pack("<Q", 300_000_000)
    fcs_at, fcs_len = _zstd_size_field(data, chunks[k])
    out += [
        ("chunk length lies", data[:chunks[k].start + 8] + b"\x01" + data[chunks[k].start + 9:],
         {"bad": None, "summary": True}),  # the summary's index knows the true length
        ("chunk size lies", data[:size_at] + lie + data[size_at + 8:], {"bad": None, "summary": True}),
        ("chunk size lies, no summary", (data[:size_at] + lie + data[size_at + 8:])[:base.summary_start],
         {"bad": k, "cut": base.summary_start}),
        ("zstd frame size lies", data[:fcs_at] + (300_000_000).to_bytes(fcs_len, "little") + data[fcs_at + fcs_len:],
         {"bad": k, "summary": True}),
    ]
    assert len(out) == 50 and fcs_len == 4
    return out


def _kept(base: Base, want: dict) -> tuple[list[int], bool]:
    cut = want.get("cut", len(base.data))
    kept = [i for i, c in enumerate(base.chunks) if c.end <= cut and i != want.get("bad")]
    return kept, "cut" not in want


def test_fifty_damaged_recordings_load_in_part_or_are_refused_in_bounded_time_and_memory(base, tmp_path):
    load(base.path)  # the decoders' imports, once
    intact = load(base.path)
    assert intact.kind == "whole" and intact.text == ""
    all_messages = counts(base.path)
    failures, kinds = [], Counter()
    for i, (what, data, want) in enumerate(damaged_files(base)):
        path = tmp_path / f"d{i}.mcap"
        path.write_bytes(data)
        got = load(path)
        kinds[got.kind] += 1
        if got.kind == "traceback":
            failures.append(f"{what}: {got.text}")
            continue
        assert got.peak <= 2 * intact.peak, f"{what}: {got.peak / 1e6:.1f} MB against {intact.peak / 1e6:.1f} intact"
        assert got.seconds < 10.0, f"{what} took {got.seconds:.1f} s"
        assert "\n" not in got.text, f"{what}: {got.text}"
        if "names" in want:  # edited metadata: refused, naming the key
            assert got.kind == "refused" and f"{want['names']} = " in got.text, f"{what}: {got.text}"
            continue
        if got.kind == "whole":  # damage where no message is (an index, a chunk header's time field)
            assert counts(path) == all_messages, what
            continue
        if "bad" in want or "cut" in want:
            kept, with_summary = _kept(base, want)
            want_counts = expected(base, kept, with_summary)
            if not want_counts:
                assert got.kind == "refused" and "no messages could be read" in got.text, f"{what}: {got.text}"
                continue
            assert got.kind == "partial" and counts(path) == want_counts, f"{what}: {got.text}"
            assert "recovered" in got.text
        elif got.kind == "partial":  # random damage: never more than the intact file, and the note says so
            assert not counts(path) - all_messages and got.text, what
    assert not failures, "\n".join(failures)
    assert kinds["partial"] >= 25 and kinds["refused"] >= 5, kinds


def test_one_bad_chunk_says_which_log_times_were_lost(base, tmp_path):
    """The issue's case: one flipped bit in the first chunk lost the whole file."""
    for k in (0, 6):
        path = tmp_path / f"bad{k}.mcap"
        path.write_bytes(flipped(base.data, [middle_of(base.chunks[k])]))
        rec = Recording.load(path)
        c = base.chunks[k]
        assert [(s.start_ns, s.end_ns, s.chunks) for s in rec.lost] == [(c.start_ns, c.end_ns, 1)]
        assert f"1 of {len(base.chunks)} chunks" in rec.note
        assert f"{c.start_ns / 1e9:.3f}-{c.end_ns / 1e9:.3f} s" in rec.note
        assert not rec.complete and rec.joints["RElbowYaw"].ns  # the other chunks' joint states came back


def test_a_bad_chunk_without_a_summary_is_skipped_by_scanning(base, tmp_path):
    k = 4
    path = tmp_path / "scan.mcap"
    path.write_bytes(flipped(base.data, [middle_of(base.chunks[k])])[: base.summary_start])
    rec = Recording.load(path)
    before = max(t for _, t in base.chunks[k - 1].messages)
    after = min(t for _, t in base.chunks[k + 1].messages)
    assert (rec.lost[0].start_ns, rec.lost[0].end_ns) == (before, after)
    assert (rec.lost[0].first_byte, rec.lost[0].end_byte) == (base.chunks[k].start, base.chunks[k].end)
    assert f"bytes {base.chunks[k].start}-{base.chunks[k].end} are damaged" in rec.note


def test_an_intact_file_yields_the_records_mcaps_stream_reader_yields(base):
    """What intact files read as must not change: the same records, in the same order."""
    from mcap.stream_reader import StreamReader

    with base.path.open("rb") as f:
        theirs = list(StreamReader(f, validate_crcs=True).records)
    stream = RecordStream(base.path)
    ours = list(stream)
    assert ours == theirs and stream.complete and stream.note == "" and stream.lost == []


def test_a_damaged_chunk_shows_in_inspect(base, tmp_path, capsys):
    path = tmp_path / "bad.mcap"
    path.write_bytes(flipped(base.data, [middle_of(base.chunks[0])]))
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "INCOMPLETE" in out and "recovered: 1 of" in out and "0.000-0.250 s lost" in out


# ------------------------------------------------------------------ metadata


def _tiny(path: Path, meta: dict) -> Path:
    from romeo_sdk.interfaces.joints import JointState
    from romeo_sdk.recording import Recorder

    rec = Recorder(path, meta)
    for i in range(5):
        rec.log_joints(JointState(("RElbowYaw",), np.zeros(1), np.zeros(1), i * 0.01))
    rec.close()
    return path


@pytest.mark.parametrize("key,value,expect", [
    ("clock_step", "-0.005", "in [1e-05, 1]"), ("clock_step", "0", "in [1e-05, 1]"),
    ("clock_step", "nan", "in [1e-05, 1]"), ("clock_step", "1e300", "in [1e-05, 1]"),
    ("clock_step", "five ms", "a number of seconds"), ("command_latency", "-0.03", "in [0, 1]"),
    ("robot", "../../tmp/evil", "not a path"), ("robot", "x.toml", "not a path"),
    ("seed", "3.5", "an integer seed"), ("sensor_frames", "{}", "a JSON list of strings"),
])
def test_metadata_that_makes_no_sense_is_refused_naming_key_value_and_range(tmp_path, key, value, expect):
    path = _tiny(tmp_path / "m.mcap", {"robot": "romeo", "clock_step": "0.005", key: value})
    with pytest.raises(RecordingError) as e:
        Recording.load(path)
    msg = str(e.value)
    assert f"[romeo] {key} = {value!r}" in msg and expect in msg and "\n" not in msg
    with pytest.raises(RecordingError, match=key):  # the replay backend refuses it as it opens
        open_robot(f"replay:{path}")


def test_sensible_metadata_loads(tmp_path):
    path = _tiny(tmp_path / "ok.mcap", {"robot": "romeo", "clock_step": "0.005", "command_latency": "0.03",
                                        "seed": "None", "sensor_frames": ["camera_optical"]})
    rec = Recording.load(path)
    assert rec.clock_step == 0.005 and rec.command_latency == 0.03 and rec.sensor_frames() == ["camera_optical"]


def test_inspect_shows_refused_metadata_and_replay_refuses_it(base, tmp_path, capsys):
    path = tmp_path / "edited.mcap"
    path.write_bytes(edited(base.data, "clock_step", "-.005"))
    assert main(["inspect", str(path)]) == 0  # inspecting is how one finds what is wrong
    assert "METADATA REFUSED" in capsys.readouterr().out
    assert main(["replay", str(path), "--check"]) == 2
    err = capsys.readouterr().err
    assert "clock_step = '-.005'" in err and err.count("\n") == 1


def test_replay_check_on_a_backwards_clock_ends_at_once(base, tmp_path):
    """The issue: ``romeo replay --check`` on clock_step -.005 spun at full CPU for good."""
    path = tmp_path / "edited.mcap"
    path.write_bytes(edited(base.data, "clock_step", "-.005"))
    proc = subprocess.run([sys.executable, "-m", "romeo_sdk.cli.main", "replay", str(path), "--check"],
                          capture_output=True, text=True, timeout=HANG_S, cwd=ROOT, env=_env())
    assert proc.returncode == 2 and "clock_step" in proc.stderr and "Traceback" not in proc.stderr


# ------------------------------------------------------------------ the replay clock


@pytest.mark.parametrize("step", [0.0, -0.005, float("nan"), float("inf")])
def test_the_replay_clock_refuses_a_step_that_does_not_advance(step):
    from romeo_backend_replay.clock import ReplayClock

    with pytest.raises(RecordingError, match="positive number of seconds"):
        ReplayClock(step)


@pytest.mark.parametrize("step", [0.005, None])
def test_the_replay_clock_refuses_a_nan_sleep_and_ignores_a_negative_one(step):
    from romeo_backend_replay.clock import ReplayClock

    clock = ReplayClock(step)
    clock.start_at(1.0)
    with watchdog(5):
        clock.sleep(-0.5)  # a deadline already past: no time passes
        assert clock.now() == 1.0
        for bad in (float("nan"), float("inf")):
            with pytest.raises(CommandError, match="finite"):
                clock.sleep(bad)
        clock.sleep(0.01)
    assert clock.now() == pytest.approx(1.01)


# ------------------------------------------------------------------ what is not a recording


def _kinds(tmp_path: Path) -> list[tuple[str, str]]:
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    out = [(str(tmp_path), "is a directory"), (str(fifo), "is not a regular file (a FIFO (named pipe))")]
    if Path("/dev/zero").exists():
        out.append(("/dev/zero", "is not a regular file (a character device)"))
    if Path("/proc/self/mem").exists():
        out.append(("/proc/self/mem", "is not a regular file (a file of /proc"))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    return [*out, (str(empty), "is empty"), (str(tmp_path / "missing.mcap"), "recording not found")]


@pytest.mark.parametrize("cmd", ["inspect", "replay"])
def test_paths_that_are_no_recording_are_refused_by_what_they_are(tmp_path, capsys, cmd):
    for path, what in _kinds(tmp_path):
        with watchdog(5):  # a FIFO opened for reading would wait here for a writer
            code = main([cmd, path])
        err = capsys.readouterr().err
        assert code == 2 and what in err and err.count("\n") == 1, (path, err)


def test_a_fifo_is_not_opened_to_wait_for_a_writer(tmp_path):
    fifo = tmp_path / "run.mcap"
    os.mkfifo(fifo)
    proc = subprocess.run([sys.executable, "-m", "romeo_sdk.cli.main", "inspect", str(fifo)], capture_output=True,
                          text=True, timeout=HANG_S, cwd=ROOT, env=_env())
    assert proc.returncode == 2 and "not a regular file (a FIFO (named pipe))" in proc.stderr


# ------------------------------------------------------------------ a reader that leaves early


def _env() -> dict[str, str]:
    paths = [str(ROOT), *(str(ROOT / "backends" / b) for b in ("pybullet", "replay", "naoqi_stub"))]
    return {**os.environ, "PYTHONPATH": os.pathsep.join([*paths, os.environ.get("PYTHONPATH", "")])}


def test_inspect_into_a_reader_that_stops_after_one_line_exits_quietly(tmp_path):
    """``romeo inspect f | head -1``; 3000 metadata lines overflow the pipe, so the reader leaves mid-write."""
    path = _long_metadata(tmp_path / "long.mcap")
    proc = subprocess.Popen([sys.executable, "-m", "romeo_sdk.cli.main", "inspect", str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT, env=_env())
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=HANG_S) == 141
    assert first.startswith(str(path).encode()) and err == ""


def _long_metadata(path: Path) -> Path:
    from romeo_sdk.interfaces.joints import JointState
    from romeo_sdk.recording import Recorder

    rec = Recorder(path, {"robot": "romeo"})
    rec.add_metadata("notes", {f"key{i:05d}": "x" * 40 for i in range(3000)})
    rec.log_joints(JointState(("RElbowYaw",), np.zeros(1), np.zeros(1), 0.0))
    rec.close()
    return path


def test_a_damaged_metadata_record_is_named_and_the_messages_all_come_back(base, tmp_path):
    i = base.data.index(b"romeo-sdk")  # inside the romeo record's versions: no longer UTF-8
    path = tmp_path / "meta.mcap"
    path.write_bytes(base.data[:i] + b"\xff" + base.data[i + 1:])
    rec = Recording.load(path)
    assert "the metadata record romeo is damaged" in rec.note and "romeo" not in rec.metadata
    assert rec.clock_step is None and counts(path) == counts(base.path)  # a replay of it is not held bit for bit


def test_a_file_of_fake_chunk_headers_is_searched_in_bounded_time(tmp_path):
    """Every 49 bytes a chunk header that claims the rest of the file: the search must not read them all."""
    n, step = 1 << 20, 49
    buf = bytearray(b"\x89MCAP0\r\n" + bytes(n))
    for at in range(8, n - step, step):
        head = struct.pack("<BQQQQII", 0x06, len(buf) - at - 9, 0, 0, 100, 1, 4) + b"zstd"
        buf[at:at + len(head)] = head
    path = tmp_path / "fake.mcap"
    path.write_bytes(bytes(buf))
    t0 = time.perf_counter()
    with watchdog(HANG_S), pytest.raises(RecordingError, match="gave up"):
        Recording.load(path)
    assert time.perf_counter() - t0 < 10.0
