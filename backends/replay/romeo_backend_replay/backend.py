"""Registered under `romeo_sdk.backends`; not implemented yet."""

from __future__ import annotations

from romeo_sdk.errors import BackendUnavailableError
from romeo_sdk.hardware import Backend as _Backend
from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware


class Backend(_Backend):
    name = "replay"
    description = "MCAP replay, issue 6"
    available = False

    def create(self, uri: BackendURI, options: BackendOptions) -> Hardware:
        raise BackendUnavailableError(f"backend '{self.name}' is not implemented yet ({self.description})")
