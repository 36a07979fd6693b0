"""A NAOqi stub per evaluation job: the door served by ``romeo naoqi-stub``, judged from the stub's world.

``romeo eval door --backend naoqi`` runs each door's episode over the NAOqi
protocol against a stub of its own on a free loopback port; the judge reads
the stub's world through ``RomeoStubWorld`` (``StubGroundTruth``), never the
robot's connection, which has no ground truth, as a real robot's has none.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from romeo_sdk.errors import CommandError
from romeo_sdk.hardware import BackendOptions, BackendURI, Simulation
from romeo_sdk.interfaces.camera import RGBDFrame
from romeo_sdk.interfaces.ground_truth import GroundTruth

from .launch import StubProcess
from .stub_world import SERVICE


class StubGroundTruth(GroundTruth):
    """The stub's world's answers; the scene-building calls (teleports, renders) are not served."""

    def __init__(self, url: str) -> None:
        import qi

        from . import quiet_qi

        quiet_qi()
        self._session = qi.Session()
        self._session.connect(url)
        self._world = self._session.service(SERVICE)

    def close(self) -> None:
        self._session.close()

    def _ask(self, question: str) -> Any:
        return self._world.groundTruth(question)

    def hinge_angle(self) -> float:
        return float(self._ask("hinge_angle"))

    def handle_angle(self) -> float:
        return float(self._ask("handle_angle"))

    def latched(self) -> bool:
        return bool(self._ask("latched"))

    def grasped(self) -> bool:
        return bool(self._ask("grasped"))

    def self_collisions(self) -> list[tuple[str, str]]:
        return [(str(a), str(b)) for a, b in self._ask("self_collisions")]

    def T_base_handle(self) -> np.ndarray:
        return np.asarray(self._ask("T_base_handle"), float)

    def T_world_base(self) -> np.ndarray:
        return np.asarray(self._ask("T_world_base"), float)

    def _not_served(self, what: str) -> CommandError:
        return CommandError(f"the NAOqi stub's world does not serve {what} to an evaluator")

    def T_base_hand(self, arm: str | None = None) -> np.ndarray:
        raise self._not_served("the true hand pose")

    def swing_clearance(self, angle: float) -> float:
        raise self._not_served("swing clearances")

    def overview_image(self, width: int = 800, height: int = 600) -> np.ndarray:
        raise self._not_served("an overview image")

    def render_camera(self, T_base_camera: np.ndarray, resolution: str = "vga", frames: int = 1,
                      light: dict | None = None) -> list[RGBDFrame]:
        raise self._not_served("camera renders")

    def set_joint_positions(self, positions: dict[str, float]) -> None:
        raise self._not_served("teleports")


@contextmanager
def stub_simulation(uri: BackendURI, options: BackendOptions) -> Iterator[Simulation]:
    """``options.world`` (a DoorSpec) served by a stub; ``naoqi?renderer=egl`` picks the world's render path,
    ``naoqi?latency=S`` the latency the client's loops predict across."""
    if options.world is None or not hasattr(options.world, "save"):
        raise CommandError("a NAOqi stub simulation serves a door: give it a DoorSpec world")
    world = "pybullet" + (f"?renderer={uri.query['renderer']}" if "renderer" in uri.query else "")
    with tempfile.TemporaryDirectory(prefix="romeo-stub-") as tmp:
        door = Path(tmp) / "door.json"
        options.world.save(door)
        args = ["--world", world, "--door", str(door), "--seed", str(options.seed),
                "--profile", options.profile.name]
        with StubProcess(args) as stub:
            gt = StubGroundTruth(stub.url)
            try:
                client = stub.uri + (f"?latency={uri.query['latency']}" if "latency" in uri.query else "")
                yield Simulation(client, gt)
            finally:
                gt.close()
