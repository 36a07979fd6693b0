"""Backend plugins: discovered through the ``romeo_sdk.backends`` entry-point group,
chosen by URI, imported only when chosen (so a broken or heavy backend costs
nothing to users of another)."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qsl

from romeo_sdk.errors import BackendNotFoundError, BackendUnavailableError
from romeo_sdk.hardware import Backend, BackendOptions, BackendURI
from romeo_sdk.model import KinematicModel
from romeo_sdk.plugins import load_entry_point
from romeo_sdk.profiles.profile import RobotProfile, load_profile

if TYPE_CHECKING:
    from romeo_sdk.robot import Robot

ENTRY_POINT_GROUP = "romeo_sdk.backends"


def parse_uri(uri: str) -> BackendURI:
    """``pybullet``, ``pybullet?gui=1``, ``replay:run.mcap?speed=2``, ``naoqi://127.0.0.1:9559``."""
    if not isinstance(uri, str) or not uri.strip():
        raise BackendNotFoundError(f"empty backend URI; installed: {_installed_text()}")
    raw = uri.strip()
    head, _, query = raw.partition("?")
    if "://" in head:
        scheme, _, target = head.partition("://")
    elif ":" in head:
        scheme, _, target = head.partition(":")
    else:
        scheme, target = head, ""
    return BackendURI(raw, scheme.lower(), target, dict(parse_qsl(query, keep_blank_values=True)))


def with_query(uri: str, **options: str) -> str:
    """``uri`` with these query options set, replacing the ones it had: ``with_query("pybullet?gui=1",
    renderer="egl")`` is ``pybullet?gui=1&renderer=egl``."""
    head, _, query = uri.strip().partition("?")
    kept = dict(parse_qsl(query, keep_blank_values=True))
    kept.update(options)
    return head + "?" + "&".join(f"{k}={v}" for k, v in kept.items())


@dataclass(frozen=True)
class BackendInfo:
    name: str
    value: str  # "module:attr"
    distribution: str


def installed_backends() -> dict[str, BackendInfo]:
    out: dict[str, BackendInfo] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else "?"
        out[ep.name] = BackendInfo(ep.name, ep.value, dist)
    return dict(sorted(out.items()))


def _installed_text() -> str:
    names = list(installed_backends())
    return ", ".join(names) if names else "none (install romeo-backend-pybullet)"


def load_backend(name: str) -> Backend:
    found = load_entry_point(ENTRY_POINT_GROUP, name, "backend", BackendUnavailableError)
    if found is not None:
        cls, value = found
        backend = cls()
        if not isinstance(backend, Backend):
            raise BackendUnavailableError(f"entry point '{name}' ({value}) is not a Backend")
        return backend
    raise BackendNotFoundError(f"unknown backend '{name}'; installed backends: {_installed_text()}")


def open_robot(
    uri: str,
    profile: str | Path | RobotProfile = "romeo",
    *,
    world: Any = None,
    seed: int = 0,
    record: str | Path | None = None,
    **extra: Any,
) -> Robot:
    """Create a ``Robot`` for ``uri`` (not yet connected: use it in a ``with`` block).

    ``record``: an MCAP file that gets every frame, joint state and command
    the backend sees (Foxglove schemas), closed when the robot disconnects.
    """
    from romeo_sdk.robot import Robot

    parsed = parse_uri(uri)
    backend = load_backend(parsed.scheme)
    if not backend.available:
        raise BackendUnavailableError(
            f"backend '{parsed.scheme}' is registered but not implemented yet "
            f"({backend.description}); available now: "
            f"{', '.join(n for n in installed_backends() if _is_available(n)) or 'none'}"
        )
    prof = profile if isinstance(profile, RobotProfile) else load_profile(profile)
    options = BackendOptions(profile=prof, model=KinematicModel(prof), seed=seed, world=world,
                             extra=extra)
    hw = backend.create(parsed, options)
    if record is not None:
        from romeo_sdk.recording import Recorder, RecordingHardware

        meta = {"robot": prof.name, "backend": uri, "seed": str(seed), "versions": _versions()}
        if hw.clock_step is not None:
            meta["clock_step"] = repr(float(hw.clock_step))
        if hw.command_latency > 0.0:  # the control loops predicted across it: a re-run must too
            meta["command_latency"] = repr(float(hw.command_latency))
        if world is not None and hasattr(world, "to_json"):
            meta["door_spec"] = world.to_json(indent=None)
        hands = [a.tip_frame for a in prof.arms.values()]
        # the transforms the tap records beside each camera frame (a re-run compares only the app's own)
        meta["sensor_frames"] = [f"{c}_optical" for c in prof.cameras] + hands
        hw = RecordingHardware(hw, Recorder(record, meta), frames=hands)
    return Robot(hw, parsed, options)


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {}
    backends = sorted({info.distribution for info in installed_backends().values() if info.distribution})
    for dist in ("romeo-sdk", *backends, "placo", "pin", "open3d", "mcap", "numpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def _is_available(name: str) -> bool:
    try:
        return load_backend(name).available
    except Exception:
        return False
