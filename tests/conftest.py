"""Shared fixtures. The contract suite runs over every backend listed in CONTRACT_BACKENDS."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from romeo_sdk import open_robot
from romeo_sdk.testing.contract import feed  # noqa: F401 (tests import it from here too)
from romeo_sdk.world.door_spec import DoorSpec

# the NAOqi tests' fixtures (the profile and model, a stub on the kinematic world), one definition for all
pytest_plugins = ["tests.naoqi_support"]

# Backends the contract suite must pass; naoqi joins when it exists.
CONTRACT_BACKENDS = ["pybullet", "replay"]

REPO = Path(__file__).resolve().parents[1]
# third-party mesh handles: ../shared/handles beside the clone (as in CI), or $ROMEO_HANDLES
SHARED_HANDLES = Path(os.environ.get("ROMEO_HANDLES", REPO.parent / "shared" / "handles"))


def mesh_handle_dirs() -> list[Path]:
    if not SHARED_HANDLES.is_dir():
        return []
    return sorted(d for d in SHARED_HANDLES.iterdir() if d.is_dir() and any(d.glob("*.stl")))


def eval_draw(index: int, seed: int = 0) -> DoorSpec:
    """Door ``index`` of ``romeo eval door --seed SEED`` (no mesh handles) before the eval steps the robot
    clear of the door's swing (``stand_clear``)."""
    from apps.door_opening.tools.eval_door import door_drawn

    return door_drawn(seed, index, [])


@pytest.fixture(params=CONTRACT_BACKENDS)
def backend_uri(request) -> str:
    return request.param


@pytest.fixture
def robot(backend_uri, request, tmp_path):
    if backend_uri != "replay":
        with open_robot(backend_uri, world=DoorSpec.random(3), seed=7) as r:
            yield r
        return
    # A replay can only answer what was recorded: the test first runs on PyBullet with a recorder
    # attached, then again on the replay of that recording. It must pass on the replayed sensors,
    # and every command it sends must be the one recorded, bit for bit.
    path = tmp_path / "contract.mcap"
    params = getattr(request.node, "callspec", None)
    kwargs = {k: v for k, v in (params.params.items() if params else []) if k != "backend_uri"}
    with open_robot("pybullet", world=DoorSpec.random(3), seed=7, record=path) as r:
        request.function(r, **kwargs)
    with open_robot(f"replay:{path}") as r:
        yield r
    report = r.hardware.replay_report()
    assert report.ok, report.render()
