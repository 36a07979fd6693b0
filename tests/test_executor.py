"""Where evaluation jobs run: the same rows in this process, a process pool, and a Ray cluster on loopback."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from romeo_sdk.cli.main import main
from romeo_sdk.errors import RomeoError
from romeo_sdk.evaluation.executor import run_jobs

# what a row may differ in between two runs of the same seeded job: how long things took
TIMING = {"first_ms", "track_ms", "wall_time_s"}


def _square(job: int) -> tuple[int, int]:
    return job, job * job


def test_every_executor_refuses_what_it_cannot_do():
    with pytest.raises(RomeoError, match="executor 'dask' unknown; choose one of local, ray"):
        list(run_jobs(_square, [1], executor="dask"))
    with pytest.raises(RomeoError, match="--address names a Ray cluster"):
        list(run_jobs(_square, [1], executor="local", address="127.0.0.1:6379"))
    with pytest.raises(RomeoError, match="--workers must be at least 1"):
        list(run_jobs(_square, [1], workers=0))
    assert sorted(run_jobs(_square, range(5), workers=2)) == [(i, i * i) for i in range(5)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_head():
    """A Ray head on loopback with two CPUs, stopped after the module's tests."""
    pytest.importorskip("ray")
    ray_cli = Path(sys.executable).with_name("ray")
    port = _free_port()
    tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's sockets need a short path
    cmd = [str(ray_cli), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
           "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}",
           "--object-store-memory=200000000"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=180)
    try:
        yield f"127.0.0.1:{port}"
    finally:
        _stop_cluster(tmp)
        shutil.rmtree(tmp, ignore_errors=True)


def _stop_cluster(tmp: str) -> None:
    """Stop this test's Ray processes only (``ray stop`` would stop every cluster on the machine): each
    daemon names the cluster's temp dir on its command line, and the agents and workers descend from them."""
    def ours() -> list[int]:
        parent, named = {}, set()
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                parent[int(proc.name)] = int((proc / "stat").read_text().rpartition(")")[2].split()[1])
                if tmp.encode() in (proc / "cmdline").read_bytes():
                    named.add(int(proc.name))
            except (OSError, ValueError, IndexError):
                pass
        found, grew = set(named), True
        while grew:
            more = {p for p, pp in parent.items() if pp in found} - found
            found |= more
            grew = bool(more)
        return sorted(found)

    tree = ours()  # taken before any dies: an orphaned agent is re-parented and would be lost
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in tree:
            with contextlib.suppress(OSError):
                os.kill(pid, sig)
        for _ in range(50):
            if not any(Path(f"/proc/{pid}").exists() for pid in tree):
                return
            time.sleep(0.2)


def _outcomes(rows: list[dict]) -> list[dict]:
    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k not in TIMING}
        return x

    return [strip(r) for r in rows]


@pytest.mark.xdist_group("ray")
def test_a_perception_evaluation_on_a_ray_cluster_gives_the_process_pools_rows(ray_head, tmp_path, capsys):
    common = ["eval", "perception", "--views", "6", "--seed", "4"]
    assert main([*common, "--workers", "2", "--json", str(tmp_path / "pool.json")]) == 0
    assert main([*common, "--executor", "ray", "--address", ray_head, "--json", str(tmp_path / "ray.json")]) == 0
    pool, ray = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("pool", "ray"))
    assert [r["index"] for r in ray["per_view"]] == list(range(6))
    assert _outcomes(ray["per_view"]) == _outcomes(pool["per_view"])
    assert ray["detection_rate"] == pool["detection_rate"]
    assert (tmp_path / "ray.png").stat().st_size > 10_000  # the same report


@pytest.mark.xdist_group("ray")
def test_a_door_evaluation_on_a_ray_cluster_gives_the_rows_of_this_process(ray_head, tmp_path, monkeypatch):
    """The door evaluation's jobs reach the cluster and its rows come back whole (episodes that need no
    simulator: doors refused at setup, real rows; the whole episodes are compared in the tuning log)."""
    import argparse

    from apps.door_opening.tools import eval_door as door_eval
    from romeo_sdk.errors import DoorSpecError

    def episode(job):
        return door_eval._setup_failed(*job[:5], DoorSpecError(f"door {job[1]} refused"))

    monkeypatch.setattr(door_eval, "_episode", episode)
    out = {}
    for name, kw in (("here", {"workers": 1}), ("ray", {"workers": 2, "executor": "ray", "address": ray_head})):
        args = argparse.Namespace(doors=6, seed=3, mode="ours", close=True, handles=None, resume=False,
                                  json=str(tmp_path / f"{name}.json"), **kw)
        assert door_eval.run(args) == 0
        out[name] = json.loads((tmp_path / f"{name}.json").read_text())
    assert [r["index"] for r in out["ray"]["episodes"]] == list(range(6))
    assert _outcomes(out["ray"]["episodes"]) == _outcomes(out["here"]["episodes"])


def test_a_cluster_that_is_not_there_is_named_with_how_to_start_one(capsys):
    pytest.importorskip("ray")
    rc = main(["eval", "perception", "--views", "1", "--executor", "ray", "--address",
               f"127.0.0.1:{_free_port()}", "--json", "/dev/null"])
    assert rc != 0
    err = capsys.readouterr().err
    assert "could not connect to the Ray cluster at 127.0.0.1:" in err and "ray start --head" in err
