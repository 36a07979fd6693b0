"""Where evaluation jobs run: the same rows in this process, a process pool, and a Ray cluster on loopback."""

from __future__ import annotations

import contextlib
import importlib.util
import ipaddress
import json
import os
import secrets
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


def _need_ray() -> None:
    # not importorskip: Ray must not be imported before the executor keeps it on loopback
    if importlib.util.find_spec("ray") is None:
        pytest.skip("Ray is not installed (pip install 'romeo-sdk[cluster]')")


@pytest.fixture(scope="module")
def ray_head():
    """A Ray head with two CPUs, on loopback only, with a token of its own, stopped after the module's tests.

    Set up as docs/evaluation.md says a user sets up a one-host cluster, except that the token is this
    test's (in the environment, for the head and for this process as its client), not one in ~/.ray."""
    _need_ray()
    ray_cli = Path(sys.executable).with_name("ray")
    port = _free_port()
    tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's sockets need a short path
    env = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(16)}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    cmd = [str(ray_cli), "start", "--head", f"--port={port}", "--num-cpus=2",
           "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}",
           "--object-store-memory=200000000"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
        assert done.returncode == 0, f"ray start failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
        yield f"127.0.0.1:{port}", tmp
    finally:
        _stop_cluster(tmp)
        shutil.rmtree(tmp, ignore_errors=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _cluster_pids(tmp: str) -> list[int]:
    """This test's Ray processes: each daemon names the cluster's temp dir on its command line, and the
    agents and workers descend from them."""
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


def _listening(pids: list[int]) -> list[str]:
    """The addresses the processes listen on (TCP, IPv4 and IPv6), from /proc."""
    inodes = set()
    for pid in pids:
        with contextlib.suppress(OSError):
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                with contextlib.suppress(OSError):
                    link = os.readlink(fd)
                    if link.startswith("socket:["):
                        inodes.add(link[8:-1])
    out = []
    for table, width in (("tcp", 4), ("tcp6", 16)):
        with contextlib.suppress(OSError):
            for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
                cols = line.split()
                if cols[3] == "0A" and cols[9] in inodes:  # 0A: LISTEN
                    hexaddr = cols[1].split(":")[0]
                    raw = bytes.fromhex(hexaddr)
                    # /proc gives each 32-bit word in host (little-endian) order
                    words = b"".join(raw[i:i + 4][::-1] for i in range(0, width, 4))
                    out.append(str(ipaddress.ip_address(words)))
    return out


def _on_loopback(addr: str) -> bool:
    ip = ipaddress.ip_address(addr)
    return ip.is_loopback or (ip.version == 6 and ip.ipv4_mapped is not None and ip.ipv4_mapped.is_loopback)


@pytest.mark.xdist_group("ray")
def test_the_test_cluster_listens_on_loopback_only(ray_head):
    """Ray would turn 127.0.0.1 into the host's reachable address and listen on every interface."""
    addrs = _listening(_cluster_pids(ray_head[1]))
    assert addrs, "found none of the cluster's listening sockets"
    assert all(_on_loopback(a) for a in addrs), addrs


# run in a fresh process (this one may have imported Ray already); its Ray workers find tests/ on PYTHONPATH
_OWN_CLUSTER = """
import json, os
from tests.test_executor import _listening, _cluster_pids_under, _square
from romeo_sdk.evaluation.executor import run_jobs
jobs = run_jobs(_square, [3, 4], workers=1, executor="ray")
first = next(jobs)
addrs = _listening(_cluster_pids_under(os.getpid()))  # while the cluster is up
rest = list(jobs)
print(json.dumps({"rows": sorted([first, *rest]), "addrs": addrs}))
"""


def _cluster_pids_under(root: int) -> list[int]:
    """A process and all its descendants."""
    parent = {}
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            with contextlib.suppress(OSError, ValueError, IndexError):
                parent[int(proc.name)] = int((proc / "stat").read_text().rpartition(")")[2].split()[1])
    found, grew = {root}, True
    while grew:
        more = {p for p, pp in parent.items() if pp in found} - found
        found |= more
        grew = bool(more)
    return sorted(found)


@pytest.mark.xdist_group("ray")
def test_a_cluster_of_its_own_runs_the_jobs_on_loopback_only(tmp_path):
    """Without --address the evaluation starts a one-CPU cluster in its own process, and every socket it
    and that cluster's processes listen on is on loopback."""
    _need_ray()
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    root = str(Path(__file__).resolve().parents[1])
    done = subprocess.run([sys.executable, "-c", _OWN_CLUSTER], capture_output=True, text=True, timeout=300,
                          env={**env, "HOME": str(tmp_path), "PYTHONPATH": root}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["rows"] == [[3, 9], [4, 16]]
    assert out["addrs"] and all(_on_loopback(a) for a in out["addrs"]), out["addrs"]


def _stop_cluster(tmp: str) -> None:
    """Stop this test's Ray processes only (``ray stop`` would stop every cluster on the machine)."""
    tree = _cluster_pids(tmp)  # taken before any dies: an orphaned agent is re-parented and would be lost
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
    assert main([*common, "--executor", "ray", "--address", ray_head[0], "--json", str(tmp_path / "ray.json")]) == 0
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
    for name, kw in (("here", {"workers": 1}), ("ray", {"workers": 2, "executor": "ray", "address": ray_head[0]})):
        args = argparse.Namespace(doors=6, seed=3, mode="ours", close=True, handles=None, resume=False,
                                  json=str(tmp_path / f"{name}.json"), **kw)
        assert door_eval.run(args) == 0
        out[name] = json.loads((tmp_path / f"{name}.json").read_text())
    assert [r["index"] for r in out["ray"]["episodes"]] == list(range(6))
    assert _outcomes(out["ray"]["episodes"]) == _outcomes(out["here"]["episodes"])


def test_a_cluster_that_is_not_there_is_named_with_how_to_start_one(capsys):
    _need_ray()
    rc = main(["eval", "perception", "--views", "1", "--executor", "ray", "--address",
               f"127.0.0.1:{_free_port()}", "--json", "/dev/null"])
    assert rc != 0
    err = capsys.readouterr().err
    assert "could not connect to the Ray cluster at 127.0.0.1:" in err and "ray start --head" in err
