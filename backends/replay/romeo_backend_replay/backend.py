"""Registered under ``romeo_sdk.backends`` as ``replay``: ``replay:FILE.mcap[?speed=K&tolerance=X]``."""

from __future__ import annotations

from romeo_sdk.errors import CommandError
from romeo_sdk.hardware import Backend as _Backend
from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware

OPTIONS = ("speed", "tolerance")


class Backend(_Backend):
    name = "replay"
    description = "an MCAP recording played back: recorded sensors on a replay clock, commands compared"

    def create(self, uri: BackendURI, options: BackendOptions) -> Hardware:
        from romeo_backend_replay.hardware import ReplayHardware

        if not uri.target:
            raise CommandError("the replay backend needs a recording: replay:FILE.mcap")
        unknown = sorted(set(uri.query) - set(OPTIONS))
        if unknown:
            raise CommandError(f"replay has no option {', '.join(unknown)}; it takes {', '.join(OPTIONS)}")
        values = {}
        for key in OPTIONS:
            try:
                values[key] = float(uri.query.get(key, 0.0))
            except ValueError:
                raise CommandError(f"replay option {key} must be a number, got {uri.query[key]!r}") from None
            if not 0.0 <= values[key] < 1e6:
                raise CommandError(f"replay option {key} must be 0 or more, got {values[key]}")
        return ReplayHardware(uri.target, options, speed=values["speed"], tolerance=values["tolerance"])
