"""Where third-party handle meshes come from: ``--handles DIR``, ``$ROMEO_HANDLES``, or ``../shared/handles``.

Each mesh handle is a folder of STL parts (see ``DoorSpec``); a folder of such
folders is what the commands take.
"""

from __future__ import annotations

import os
from pathlib import Path

from romeo_sdk.errors import RomeoError

ENV = "ROMEO_HANDLES"


def handle_dirs(root: str | Path | None) -> list[Path]:
    """The mesh-handle folders under ``root`` (or ``$ROMEO_HANDLES``); none when neither is given."""
    root = root or os.environ.get(ENV)
    if not root:
        return []
    base = Path(root)
    if not base.is_dir():
        raise RomeoError(f"handle mesh folder not found: {base} (give --handles DIR, or set ${ENV})")
    return _handles_in(base)


def default_handle_dirs() -> list[Path]:
    """``$ROMEO_HANDLES``, else the shared handles beside the clone (``../shared/handles``), when present.

    Evaluations mix these into their doors by default, so that perception and
    the app are judged on handles the project did not model.
    """
    root = os.environ.get(ENV) or str(Path(__file__).resolve().parents[3] / "shared" / "handles")
    base = Path(root)
    return _handles_in(base) if base.is_dir() else []


def _handles_in(base: Path) -> list[Path]:
    return sorted(d for d in base.iterdir() if d.is_dir() and any(d.glob("*.stl")))
