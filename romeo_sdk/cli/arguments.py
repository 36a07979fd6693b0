"""Argument types the commands share: a number argparse refuses is a one-line usage error, exit 2.

Seeds seed numpy's generators, which take only integers from 0 to 2**32 - 1
(``--door-seed -1`` was a numpy traceback); counts below 1 make nothing to do.
"""

from __future__ import annotations

import argparse

SEED_MAX = 2**32 - 1


def seed(text: str) -> int:
    """A seed: an integer from 0 to 2**32 - 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (a seed is 0 to {SEED_MAX})") from None
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"{value} is out of range: a seed is 0 to {SEED_MAX}")
    return value


__all__ = ["SEED_MAX", "seed"]
