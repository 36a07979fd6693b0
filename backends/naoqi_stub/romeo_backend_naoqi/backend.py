"""Registered under `romeo_sdk.backends`; not implemented yet."""

from __future__ import annotations

from romeo_sdk.errors import BackendUnavailableError
from romeo_sdk.hardware import Backend as _Backend
from romeo_sdk.hardware import BackendOptions, BackendURI, Hardware


class Backend(_Backend):
    name = "naoqi"
    description = "NAOqi protocol stub and real robots"
    available = False

    def create(self, uri: BackendURI, options: BackendOptions) -> Hardware:
        raise BackendUnavailableError(f"backend '{self.name}' is not implemented yet ({self.description})")
