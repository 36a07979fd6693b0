"""A `romeo door` stopped by SIGTERM or by two quick Ctrl-Cs stops its arms and closes its recording whole.

Each test runs the door demo (PyBullet, headless) in a child process with a
recording, waits until the arm is on its way to the handle, sends the signal(s),
and reads the recording back: its footer is there, and the last velocity
command of every arm is a stop.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from romeo_sdk.recording.reader import Recording

REPO = Path(__file__).resolve().parents[1]
WAIT_S = 120.0  # for the child to reach the approach, and again to exit


def _door_until_moving(tmp_path: Path) -> tuple[subprocess.Popen, Path, Path]:
    rec, err = tmp_path / "run.mcap", tmp_path / "stderr.txt"
    child = subprocess.Popen([sys.executable, "-m", "romeo_sdk.cli.main", "door", "--record", str(rec)],
                             cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=err.open("w"))
    deadline = time.monotonic() + WAIT_S
    while "approach" not in err.read_text(errors="replace"):
        if child.poll() is not None or time.monotonic() > deadline:
            child.kill()
            pytest.fail(f"the door run never reached its approach:\n{err.read_text()[-2000:]}")
        time.sleep(0.05)
    time.sleep(0.5)  # well into the approach: the arm moves
    return child, rec, err


def _assert_stopped_and_whole(rec: Path, err: Path, rc: int, want_rc: int, name: str) -> None:
    text = err.read_text(errors="replace")
    assert rc == want_rc, f"exit {rc}: ...{text[-1500:]}"
    assert f"interrupted ({name}); the robot was stopped" in text
    assert "Traceback" not in text, text[-3000:]
    run = Recording.load(rec)
    assert run.complete, run.note  # the footer was written
    last: dict[tuple[str, ...], tuple[float, ...]] = {}
    moved = False
    for _ns, names, values in run.commands["velocities"]:
        last[names] = values
        moved = moved or any(v != 0.0 for v in values)
    assert moved, "the arm never moved before the signal: the test proves nothing"
    assert last and all(all(v == 0.0 for v in vals) for vals in last.values()), last


@pytest.mark.xdist_group("signals")
def test_sigterm_stops_the_arms_and_closes_the_recording(tmp_path):
    child, rec, err = _door_until_moving(tmp_path)
    child.send_signal(signal.SIGTERM)
    rc = child.wait(timeout=WAIT_S)
    _assert_stopped_and_whole(rec, err, rc, 128 + signal.SIGTERM, "SIGTERM")


@pytest.mark.xdist_group("signals")
def test_two_ctrl_c_6_ms_apart_stop_the_arms_and_close_the_recording(tmp_path):
    child, rec, err = _door_until_moving(tmp_path)
    os.kill(child.pid, signal.SIGINT)
    time.sleep(0.006)
    os.kill(child.pid, signal.SIGINT)
    rc = child.wait(timeout=WAIT_S)
    _assert_stopped_and_whole(rec, err, rc, 130, "SIGINT")


def test_a_signal_while_stopping_is_reported_and_ignored():
    """In process: the first signal raises, the next ones while the block unwinds do not."""
    from romeo_sdk.cli.signals import Interrupted, stop_on_signals

    cleaned = []
    with pytest.raises(Interrupted) as e, stop_on_signals():
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)  # the handler raises here
        finally:
            os.kill(os.getpid(), signal.SIGINT)  # a second signal during the clean-up
            time.sleep(0.05)
            cleaned.append(True)
    assert e.value.signum == signal.SIGTERM and e.value.exit_code == 143
    assert cleaned == [True]
    # the process is on its way out: a late Ctrl-C is still ignored, not a second interrupt
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with stop_on_signals():
        pass
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # a block with no signal puts it back
