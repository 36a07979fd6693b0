"""Recording to MCAP: Foxglove schemas, CRCs, crash recovery and untrusted files."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.cli.main import main
from romeo_sdk.recording import Recorder
from romeo_sdk.recording.inspect import summarize
from romeo_sdk.recording.recorder import RecordingError
from romeo_sdk.world.door_spec import DoorSpec

# the module fixture is built once: every test of this file runs in one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("recording")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    frames = []
    with open_robot("pybullet", world=DoorSpec.random(2), seed=4, record=path) as r:
        r.camera.set_resolution("qvga")
        for i in range(60):
            r.right_arm.command_velocities({"RElbowYaw": 0.2})
            r.clock.sleep(0.01)
            if i % 20 == 0:
                frames.append(r.camera.read())
        r.right_hand.set_aperture(0.4)
        r.clock.sleep(0.05)
    return path, frames, r.hardware.stats


def test_file_reads_back_with_crcs_and_foxglove_schemas(recording):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path, frames, stats = recording
    assert stats.dropped == 0 and stats.written > 0
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        names = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert names["/camera/rgb"] == names["/camera/depth"] == "foxglove.RawImage"
        assert names["/camera/calibration"] == "foxglove.CameraCalibration"
        assert names["/joint_states"] == names["/commands/velocities"] == "foxglove.JointStates"
        assert names["/tf"] == "foxglove.FrameTransform" and names["/log"] == "foxglove.Log"
        # what a replay needs exactly and Foxglove's schemas cannot carry: JSON with a JSON schema
        assert names["/camera/frame_info"] == "romeo.FrameInfo" and names["/hands"] == "romeo.HandState"
        for c in summary.channels.values():
            if c.topic in ("/camera/frame_info", "/hands"):
                assert c.message_encoding == "json" and summary.schemas[c.schema_id].encoding == "jsonschema"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["romeo"]["robot"] == "romeo" and DoorSpec.from_json(meta["romeo"]["door_spec"]).seed == 2
        assert meta["romeo.stats"]["dropped_messages"] == "0"
        depths = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/depth"])]
    assert len(depths) == len(frames)
    d = depths[0]
    assert d.encoding == "32FC1" and (d.width, d.height) == (320, 240)
    m = np.frombuffer(d.data, "<f4").reshape(240, 320)
    assert np.array_equal(m, frames[0].depth, equal_nan=True)  # metres as captured, NaN where invalid
    hand = [m for _, _, _, m in reader_iter(path, "/commands/hand")]
    assert hand and hand[-1].joints[0].position == pytest.approx(0.4)


def reader_iter(path, topic):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with path.open("rb") as f:
        yield from make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[topic])


def test_an_image_serialised_with_its_pixels_appended_parses_as_the_same_message():
    from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

    from romeo_sdk.recording.recorder import _with_bytes_field

    for n in (0, 1, 127, 128, 300, 3 * 640 * 480, 2**21 + 5):  # varint lengths of 1 to 4 bytes
        pixels = np.random.default_rng(n).integers(0, 255, n, dtype=np.uint8)
        head = RawImage(frame_id="camera_optical", width=7, height=3, encoding="rgb8", step=21)
        out = _with_bytes_field(head, RawImage.DESCRIPTOR.fields_by_name["data"].number, memoryview(pixels))
        parsed = RawImage.FromString(out.data)
        assert out.type is RawImage and parsed.data == pixels.tobytes()
        assert (parsed.frame_id, parsed.width, parsed.step, parsed.encoding) == ("camera_optical", 7, 21, "rgb8")


def test_depth_as_16uc1_millimetres(tmp_path):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from tests.synthetic import door_pose, lever_scene, render

    frame = render(lever_scene(door_pose(), 180)[0], noise=0.0015)
    rec = Recorder(tmp_path / "mm.mcap", {}, depth_encoding="16UC1")
    rec.log_rgbd(frame)
    rec.close()
    with (tmp_path / "mm.mcap").open("rb") as f:
        (_, _, _, d), = make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=["/camera/depth"])
    mm = np.frombuffer(d.data, "<u2").reshape(frame.depth.shape)
    ref = np.nan_to_num(frame.depth * 1000, nan=0)
    assert d.encoding == "16UC1" and np.max(np.abs(mm - np.round(ref))) <= 1.0  # mm, 0 where invalid
    with pytest.raises(RecordingError, match="16UC1"):
        Recorder(tmp_path / "x.mcap", {}, depth_encoding="jpeg")


def test_inspect_cli_summarises(recording, tmp_path, capsys):
    path, _, _ = recording
    out = tmp_path / "s.json"
    assert main(["inspect", str(path), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "complete" in text and "foxglove.RawImage" in text and "dropped by the recorder: 0" in text


KILL_SCRIPT = """
import os, signal, sys
from romeo_sdk import open_robot
from romeo_sdk.world.door_spec import DoorSpec
with open_robot("pybullet", world=DoorSpec.random(1), seed=0, record=sys.argv[1]) as r:
    for i in range(400):
        r.right_arm.command_velocities({"RElbowYaw": 0.1 if (i // 50) % 2 else -0.1})
        r.clock.sleep(0.01)
    os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.parametrize("run", range(3))  # the writer thread once lost whole files to a slow import, 5 runs in 8
def test_sigkill_mid_recording_loses_at_most_about_a_second(tmp_path, run):
    path = tmp_path / "killed.mcap"
    proc = subprocess.run([sys.executable, "-c", KILL_SCRIPT, str(path)], timeout=120, capture_output=True)
    assert proc.returncode == -9
    s = summarize(path)
    assert not s.complete and "recovered" in s.recovered_note
    assert s.end_s >= 4.0 - 1.1  # 4 s were simulated before the kill
    assert s.channels["/joint_states"]["messages"] > 250
    # the replay backend reads it too, says what it recovered, and replays up to there
    with open_robot(f"replay:{path}") as r:
        q0 = r.right_arm.positions()
        r.clock.sleep(1.0)
        assert not np.array_equal(r.right_arm.positions(), q0)  # the recorded arm moves
    assert "recovered" in r.hardware.replay_report().note


def _fuzz_one(data: bytes, path) -> str:
    path.write_bytes(data)
    t0 = time.perf_counter()
    try:
        s = summarize(path)
        outcome = "complete" if s.complete else "partial"
    except RecordingError:
        outcome = "rejected"
    assert time.perf_counter() - t0 < 5.0
    return outcome


def test_truncated_and_corrupted_files_are_read_in_part_or_rejected(recording, tmp_path):
    path, _, _ = recording
    data = path.read_bytes()
    rng = np.random.default_rng(0)
    seen = set()
    for i, cut in enumerate(rng.integers(0, len(data), 25)):
        seen.add(_fuzz_one(data[:cut], tmp_path / f"t{i}.mcap"))
    for i in range(25):
        buf = bytearray(data)
        for pos in rng.integers(0, len(buf), 8):
            buf[pos] ^= 0xFF
        seen.add(_fuzz_one(bytes(buf), tmp_path / f"c{i}.mcap"))
    assert "partial" in seen and "rejected" in seen


def test_not_a_recording_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_text("hello")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        summarize(bad)
    assert main(["inspect", str(tmp_path / "missing.mcap")]) == 2
    assert "not found" in capsys.readouterr().err


def test_a_paused_recorder_records_nothing_and_the_robot_still_moves(tmp_path):
    from romeo_sdk.recording.reader import Recording

    path = tmp_path / "parts.mcap"
    with open_robot("pybullet", world=DoorSpec.random(2), seed=4, record=path) as r:
        r.camera.set_resolution("qvga")
        elbow = r.right_arm.joint_names.index("RElbowYaw")
        seen = []
        for i in range(30):
            r.hardware.enabled = not 10 <= i < 20  # the middle ten ticks unrecorded
            r.right_arm.command_velocities({"RElbowYaw": 0.0 if 10 <= i < 20 else 0.3})  # stopped while paused
            r.camera.read()
            r.clock.sleep(0.01)
            seen.append(r.right_arm.positions()[elbow])
    rec = Recording.load(path)
    stamps = [ns / 1e9 - rec.start_ns / 1e9 for ns, _, _ in rec.commands["velocities"]]
    assert not any(0.105 <= t < 0.195 for t in stamps)  # nothing from the paused ticks
    assert any(t < 0.1 for t in stamps) and any(t >= 0.2 for t in stamps)
    # the commands reached the robot while paused: it stopped, then moved again
    assert abs(seen[19] - seen[12]) < 0.002 < seen[29] - seen[19]


def test_a_full_queue_drops_and_counts_instead_of_blocking(tmp_path):
    rec = Recorder(tmp_path / "q.mcap", {"robot": "test"}, queue_size=2)
    from romeo_sdk.interfaces.joints import JointState

    st = JointState(("a", "b"), np.zeros(2), np.zeros(2), 0.0)
    t0 = time.perf_counter()
    for i in range(5000):
        rec.log_joints(JointState(st.names, st.position, st.velocity, i * 0.01))
    assert time.perf_counter() - t0 < 2.0  # never waited on the writer
    stats = rec.close()
    assert stats.dropped > 0 and stats.written + stats.dropped == 5000


def test_bench_record_cli_writes_figures(tmp_path):
    import json

    out = tmp_path / "br.json"
    assert main(["bench", "record", "--seconds", "2", "--block", "0.5", "--repeats", "1", "--episodes", "open",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["tick_ms_recording_off"] > 0 and doc["tick_ms_recording_on"] > 0 and doc["mb_per_min"] > 0
    assert len(doc["tick_overhead_pct_per_pair"]) == 2  # four blocks: off-on, on-off
    lo, hi = doc["tick_overhead_pct_ci90"]
    assert lo <= doc["tick_overhead_pct"] <= hi
    # the door episode re-ran on its recording, bit for bit (the opening alone: the suite's time; the close
    # is the same code with close=True). How fast is the benchmark's to say, not a test's: a loaded machine
    # replayed it at 0.8x
    ep = doc["replay_episodes"]["open"]
    assert doc["replay_bit_exact"] and doc["replay_speed_x_open_only"] == ep["recorded_s"] / ep["wall_s"] > 0
    assert list(doc["replay_episodes"]) == ["open"] and doc["replay_speed_x"] is None
    assert doc["replay_episodes"]["open"]["recorded_s"] > 5.0 and doc["replay_episodes"]["open"]["success"]
