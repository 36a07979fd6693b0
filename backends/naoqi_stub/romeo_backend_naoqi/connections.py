"""Which TCP clients are connected to a listening port, read from the kernel's socket tables.

libqi tells a service nothing about who calls it or when a caller goes away,
so the stub watches its own port instead: a client whose connection closes
(killed, unplugged, exited) is seen within one poll, and its motion stopped.
Linux only, as ``qi``'s wheels are.
"""

from __future__ import annotations

from pathlib import Path

ESTABLISHED = "01"


def connected_peers(port: int) -> set[str]:
    """``remote-address:port`` of every established TCP connection to local ``port`` (IPv4 and IPv6)."""
    peers: set[str] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) < 4 or f[3] != ESTABLISHED:
                continue
            local, remote = f[1], f[2]
            if int(local.rsplit(":", 1)[1], 16) == port:
                peers.add(remote)
    return peers
