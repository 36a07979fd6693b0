"""What a path that is not a regular file is, in words, for errors that say why a file was refused.

A path from the command line may name a directory, a FIFO (opening one for
reading blocks until a writer comes) or a device (``/dev/zero`` never ends).
The world's small files and the recordings refuse such paths by what they
are, before a byte is read; both word it from here, so they say the same.
"""

from __future__ import annotations

import os
import stat

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
_PSEUDO = ("/proc", "/sys")


def file_kind(mode: int) -> str | None:
    """What a non-regular file is ("a FIFO (named pipe)"); ``None`` for a regular file."""
    for test, words in _KINDS:
        if test(mode):
            return words
    return None if stat.S_ISREG(mode) else "not a regular file"


def pseudo_file_system(st: os.stat_result) -> str | None:
    """``/proc`` or ``/sys`` where ``st`` is a file of one (regular by its stat, made up as it is read)."""
    for root in _PSEUDO:
        try:
            if os.stat(root).st_dev == st.st_dev:
                return root
        except OSError:
            continue
    return None
