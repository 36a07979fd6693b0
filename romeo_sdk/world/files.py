"""Reading the small files a world is described by (DoorSpec JSON, a mesh handle's STL parts).

A path from the command line may name a directory, a FIFO (opening one for
reading blocks until some writer comes), a device (``/dev/zero`` never ends) or
a file far larger than any DoorSpec. Each is refused by what it is, from its
``stat``, before a byte is read; the size read is capped whatever ``stat`` says
(``/proc`` files say 0).

PyBullet crashes the whole process (a segmentation fault, no exception) on a
mesh file that is not a binary STL with triangles: an ASCII STL, an empty one,
a truncated one, anything else named ``.stl``. So a mesh handle's parts are
checked here, where a bad file can still be refused with a message.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from romeo_sdk.file_kinds import file_kind

#: bytes: a DoorSpec is a few hundred; anything near this is not one
MAX_SPEC_BYTES = 1 << 20
#: bytes: the shared DoorGym handle parts are 28-164 kB each
MAX_STL_BYTES = 64 << 20

# binary STL: 80-byte header, uint32 triangle count, then per triangle a normal, 3 vertices, uint16 attribute
_TRIANGLE = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
_STL_CHECKED: dict[tuple, str | None] = {}


class FileRefusedError(Exception):
    """Why a file was not read, as a phrase that follows its path ("is a directory"); the caller words the error."""


def read_small_file(path: str | Path, limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them; ``FileRefusedError`` otherwise.

    The file is opened non-blocking and checked again once open, so a FIFO
    swapped in after the ``stat`` still cannot hang the caller.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileRefusedError("not found") from None
    except OSError as e:
        raise FileRefusedError(f"cannot be read ({e.strerror})") from None
    kind = file_kind(st.st_mode)
    if kind is not None:
        raise FileRefusedError(f"is {kind}, not a file")
    if st.st_size > limit:
        raise FileRefusedError(f"is {_size(st.st_size)}, over the {_size(limit)} limit")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise FileRefusedError(f"cannot be read ({e.strerror})") from None
    with os.fdopen(fd, "rb") as f:
        kind = file_kind(os.fstat(f.fileno()).st_mode)
        if kind is not None:
            raise FileRefusedError(f"is {kind}, not a file")
        try:
            data = f.read(limit + 1)
        except OSError as e:  # /proc/self/mem and its like: a file by its stat, unreadable in fact
            raise FileRefusedError(f"cannot be read ({e.strerror})") from None
    if len(data) > limit:
        raise FileRefusedError(f"holds more than the {_size(limit)} limit")
    return data


def stl_problem(path: str | Path) -> str | None:
    """Why ``path`` is not a binary STL the simulator can load (a phrase after its path), or ``None``.

    Every vertex is read (a NaN or a mesh of no extent makes no handle), once
    per file version: ``DoorSpec.validate`` runs at every draw of a door.
    """
    try:
        st = os.stat(path)
        key: tuple | None = (str(path), st.st_ino, st.st_size, st.st_mtime_ns)
    except OSError:
        key = None
    if key is not None and key in _STL_CHECKED:
        return _STL_CHECKED[key]
    try:
        problem = _binary_stl_problem(read_small_file(path, MAX_STL_BYTES))
    except FileRefusedError as e:
        problem = str(e)
    if key is not None:
        _STL_CHECKED[key] = problem
    return problem


def _binary_stl_problem(data: bytes) -> str | None:
    n = int.from_bytes(data[80:84], "little") if len(data) >= 84 else 0
    if n == 0 or len(data) != 84 + 50 * n:  # some binary exporters begin their header with "solid" too
        if data[:5].lower() == b"solid":
            return "is an ASCII STL; the simulator reads binary STL only: save it as a binary STL"
        if len(data) < 84:
            return f"is not a binary STL ({len(data)} bytes, less than an STL header)"
        if n == 0:
            return "is a binary STL of no triangles"
        return (f"is not a binary STL: its header declares {n} triangles, which take {84 + 50 * n} bytes, "
                f"but it has {len(data)}")
    v = np.frombuffer(data, dtype=_TRIANGLE, count=n, offset=84)["vertices"].reshape(-1, 3)
    if not np.isfinite(v).all():
        return "has vertices that are not finite numbers (NaN or inf)"
    if not (v.max(axis=0) - v.min(axis=0)).any():
        return "has all its vertices at one point"
    return None


def _size(n: int) -> str:
    return f"{n / (1 << 20):.1f} MB" if n >= 1 << 20 else f"{n} bytes"
