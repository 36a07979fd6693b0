"""The stub's open sockets, read from its own file descriptors: one closing is a client gone.

libqi tells a service nothing about who calls it or when a caller goes away,
so the stub watches its own sockets instead: libqi keeps one per connected
client and closes it when that client's connection ends (killed, unplugged,
exited), and the stub's other sockets (the listening one, its world's pipe)
live as long as it does. Listing ``/proc/self/fd`` costs about 0.1 ms here;
reading the kernel's TCP table (``/proc/net/tcp``), which would also name the
peer, cost 5-12 ms a read on this machine, a third of a core at 50 Hz.
Linux only, as ``qi``'s wheels are.
"""

from __future__ import annotations

import os

FD_DIR = "/proc/self/fd"


def open_sockets() -> set[str]:
    """The ``socket:[inode]`` of every socket this process holds open."""
    out: set[str] = set()
    try:
        fds = os.listdir(FD_DIR)
    except OSError:
        return out
    for fd in fds:
        try:
            link = os.readlink(f"{FD_DIR}/{fd}")
        except OSError:  # closed while listed
            continue
        if link.startswith("socket:"):
            out.add(link)
    return out
