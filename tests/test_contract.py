"""The contract every backend must pass (``romeo_sdk.testing.contract``), over CONTRACT_BACKENDS.

The ``robot`` fixture (conftest) opens each backend in turn; a replay runs each
test first on PyBullet with a recorder, then on its recording.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from romeo_sdk import open_robot
from romeo_sdk.testing.contract import *  # noqa: F403 (the contract's tests, run here on every backend)
from romeo_sdk.world.door_spec import DoorSpec


# ------------------------------------------------------------ determinism
def _run(uri: str, seed: int):
    with open_robot(uri, world=DoorSpec.random(5), seed=seed) as r:
        r.camera.set_resolution("qvga")
        arm = r.right_arm
        traj, frames = [], []
        for i in range(60):
            v = np.zeros(len(arm.joint_names))
            v[0] = 0.4 * math.sin(i / 10)
            v[3] = 0.3
            arm.command_velocities(v)
            r.clock.sleep(0.01)
            traj.append(arm.positions().copy())
            if i % 20 == 0:
                frames.append(r.camera.read().depth.copy())
        return np.array(traj), frames


def test_same_seed_same_run_bit_for_bit(backend_uri):
    if backend_uri == "replay":
        pytest.skip("a replay has no seed to vary: it returns its recording (test_replay re-runs one bit for bit)")
    t1, f1 = _run(backend_uri, 11)
    t2, f2 = _run(backend_uri, 11)
    assert np.array_equal(t1, t2)
    for a, b in zip(f1, f2, strict=True):
        assert np.array_equal(a, b, equal_nan=True)
    _, f3 = _run(backend_uri, 12)
    assert not np.array_equal(f1[0], f3[0], equal_nan=True)  # the seed drives the noise
