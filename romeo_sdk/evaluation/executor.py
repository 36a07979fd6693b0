"""Where an evaluation's independent, seeded jobs run: in this process, a local process pool, or Ray.

Evaluations hand over a picklable top-level function and its jobs, and get the
results back as they finish (in any order: a job's result must carry its own
key). Which executor ran a job changes nothing in its result but wall times,
because every job is seeded and shares nothing with the others.

Ray is optional (``pip install romeo-sdk[cluster]``). With ``address`` it joins
a running cluster (``ray start --head`` on one host, ``ray start --address``
on the others; every node needs the same romeo_sdk installed); without one it
starts a cluster of ``workers`` CPUs on this host, on loopback, and stops it
after.
"""

from __future__ import annotations

import ipaddress
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from romeo_sdk.errors import BackendUnavailableError, RomeoError

EXECUTORS = ("local", "ray")
RAY_PIN = "ray==2.61.0"
# Ray reads this when it is imported: switched off, a node takes the loopback address as its own
# (get_node_ip_address) instead of the host's reachable one
RAY_MULTI_NODE = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
HOW_TO_START = (f"Start one on this host with 'ray get-auth-token --generate' (once: Ray's clusters want a token) "
                f"and '{RAY_MULTI_NODE}=0 ray start --head --port=6379' (on loopback only), then pass "
                "--address 127.0.0.1:6379 (docs/evaluation.md)")


def add_executor_arguments(p) -> None:
    """``--executor`` and ``--address``, the same on every evaluation command."""
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where jobs run: local processes (--workers), or Ray (pip install 'romeo-sdk[cluster]')")
    p.add_argument("--address", metavar="HOST:PORT",
                   help="with --executor ray: a running cluster's head (default: start one on this host, "
                        "on loopback, with --workers CPUs)")


def run_jobs(run: Callable[[Any], Any], jobs: Sequence[Any], workers: int = 1, executor: str = "local",
             address: str | None = None, tasks_per_worker: int = 25) -> Iterator[Any]:
    """``run(job)`` for every job, yielded as each finishes.

    ``tasks_per_worker``: a worker process is replaced after this many jobs, so
    that what a long evaluation's processes hold on to stays bounded.
    """
    if workers < 1:
        raise RomeoError("--workers must be at least 1")
    if executor not in EXECUTORS:
        raise RomeoError(f"executor {executor!r} unknown; choose one of {', '.join(EXECUTORS)}")
    if executor == "ray":
        yield from _on_ray(run, jobs, workers, address, tasks_per_worker)
        return
    if address:
        raise RomeoError("--address names a Ray cluster: give it with --executor ray")
    if workers == 1 or len(jobs) <= 1:
        yield from map(run, jobs)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(workers, maxtasksperchild=tasks_per_worker) as pool:
        yield from pool.imap_unordered(run, jobs)


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return host == "localhost"


def _ray(address: str | None):
    """Ray, imported so that a cluster on loopback stays there.

    Ray turns a loopback node address into the host's reachable one and opens
    its ports on every interface, so ``ray.init(_node_ip_address="127.0.0.1")``
    alone would put a cluster meant for this host on the network. With
    multi-node clusters switched off before Ray is imported, a node keeps
    127.0.0.1 and binds there; a user's own setting of the variable wins.
    """
    if address is None or _is_loopback(address.rpartition(":")[0]):
        os.environ.setdefault(RAY_MULTI_NODE, "0")
    try:
        import ray
    except ImportError:
        raise BackendUnavailableError(
            f"--executor ray needs Ray: pip install 'romeo-sdk[cluster]' (that is {RAY_PIN}), "
            "or run without --executor for the local process pool") from None
    return ray


def _check_reachable(address: str) -> None:
    """Fail at once on a head that is not there: Ray itself retries for minutes before it gives up."""
    import socket

    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise RomeoError(f"--address {address!r} is not HOST:PORT (the Ray head's GCS port, 6379 by default)")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as e:
        raise RomeoError(f"could not connect to the Ray cluster at {address} ({e.strerror or e}). {HOW_TO_START}"
                         ) from None


def _check_on_loopback(ray) -> None:
    """A cluster of our own that Ray put on the network anyway (Ray imported earlier in this process,
    without ``_ray``) is stopped before it runs anything."""
    node = ray.util.get_node_ip_address()
    if not _is_loopback(node):
        ray.shutdown()
        raise RomeoError(f"Ray started this host's cluster on {node}, not on loopback; run the evaluation in a "
                         f"process that has not imported Ray yet, or set {RAY_MULTI_NODE}=0 before it starts")


def _on_ray(run, jobs, workers: int, address: str | None, tasks_per_worker: int) -> Iterator[Any]:
    ray = _ray(address)
    started = not ray.is_initialized()
    if started and address:
        _check_reachable(address)
    if started:
        kw: dict[str, Any] = {"address": address} if address else {
            "num_cpus": workers, "_node_ip_address": "127.0.0.1"}  # a cluster of our own: loopback only
        try:
            ray.init(**kw, include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False,
                     configure_logging=True)
        except (ConnectionError, RuntimeError, ValueError) as e:
            where = f"the Ray cluster at {address}" if address else "a local Ray cluster"
            raise RomeoError(f"could not connect to {where}: {e}. {HOW_TO_START}") from None
        if not address:
            _check_on_loopback(ray)
    task = ray.remote(num_cpus=1, max_calls=tasks_per_worker)(run)
    pending = [task.remote(j) for j in jobs]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in pending:  # an evaluation stopped early leaves nothing running on the cluster
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
