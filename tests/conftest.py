"""Shared fixtures. The contract suite runs over every backend listed in CONTRACT_BACKENDS."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from romeo_sdk import open_robot
from romeo_sdk.world.door_spec import DoorSpec

# Backends the contract suite must pass; replay and naoqi join when they exist.
CONTRACT_BACKENDS = ["pybullet"]

REPO = Path(__file__).resolve().parents[1]
# third-party mesh handles: ../shared/handles beside the clone (as in CI), or $ROMEO_HANDLES
SHARED_HANDLES = Path(os.environ.get("ROMEO_HANDLES", REPO.parent / "shared" / "handles"))


def mesh_handle_dirs() -> list[Path]:
    if not SHARED_HANDLES.is_dir():
        return []
    return sorted(d for d in SHARED_HANDLES.iterdir() if d.is_dir() and any(d.glob("*.stl")))


@pytest.fixture(params=CONTRACT_BACKENDS)
def backend_uri(request) -> str:
    return request.param


@pytest.fixture
def robot(backend_uri):
    with open_robot(backend_uri, world=DoorSpec.random(3), seed=7) as r:
        yield r


def feed(arm, clock, v, seconds: float, tick: float = 0.01):
    """Command ``v`` every tick for ``seconds`` (as a control loop would)."""
    applied = None
    for _ in range(round(seconds / tick)):
        applied = arm.command_velocities(v)
        clock.sleep(tick)
    return applied
