"""The simulator URI an evaluation runs every job on, checked once before the first job.

Evaluations judge what the robot did or saw against the simulator's ground
truth, so they run on the default simulator or on it with options (another
render path, say), or on a backend that serves a simulated robot of its own
kind (``naoqi``: a NAOqi stub per job, driven over the protocol, judged from
the stub's world). A wrong URI, or a renderer this machine cannot load, is
said at once, not by every worker after the first job.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from romeo_sdk.errors import RomeoError
from romeo_sdk.hardware import Simulation

SIMULATOR = "pybullet"  # the installed simulator whose ground truth the evaluations read


def _served(uri: str) -> bool:
    """Whether ``uri`` names a backend that serves simulated robots (``naoqi``)."""
    from romeo_sdk.registry import installed_backends, load_backend, parse_uri

    scheme = parse_uri(uri).scheme
    return scheme in installed_backends() and scheme != SIMULATOR and load_backend(scheme).simulates


def simulator_uri(uri: str | None, judged: str, served: bool = False) -> str:
    """``uri`` (default: the simulator) if it names the simulator, opened once; ``judged`` says what the
    evaluation judges, for the error ("the door evaluation judges doors"). ``served``: a backend that
    serves a simulated robot per job (``naoqi``) is accepted too."""
    uri = uri or SIMULATOR
    if served and _served(uri):
        return uri
    if uri.partition("?")[0] != SIMULATOR:
        also = " or on a backend that serves a simulated robot (naoqi)" if served else ""
        raise RomeoError(f"--backend {uri!r}: {judged} from the simulator's ground truth, so it runs on "
                         f"{SIMULATOR} (with options, e.g. {SIMULATOR}?renderer=egl){also}")
    if uri != SIMULATOR:
        from romeo_sdk.registry import open_robot

        with open_robot(uri, seed=0):
            pass
    return uri


@contextmanager
def simulated(uri: str, world: Any, seed: int, profile: str = "romeo") -> Iterator[Simulation]:
    """The robot a job runs on: the in-process simulator as it is, or one a backend serves for the job."""
    if uri.partition("?")[0] == SIMULATOR:
        yield Simulation(uri)
        return
    from romeo_sdk.hardware import BackendOptions
    from romeo_sdk.model import KinematicModel
    from romeo_sdk.profiles.profile import load_profile
    from romeo_sdk.registry import load_backend, parse_uri

    parsed = parse_uri(uri)
    prof = load_profile(profile)
    options = BackendOptions(profile=prof, model=KinematicModel(prof), seed=seed, world=world)
    with load_backend(parsed.scheme).simulate(parsed, options) as sim:
        yield sim
