"""Writing a benchmark's or evaluation's figures as JSON, the same way everywhere."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def plain(o: Any) -> Any:
    """numpy scalars and arrays as JSON's own types (figures are often computed with numpy)."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serializable")


def write_figures(path: str | Path, figures: dict, indent: int = 1) -> Path:
    """Write ``figures`` to ``path`` (folders made as needed) and say so."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(figures, indent=indent, default=plain) + "\n")
    print(f"wrote {p}")
    return p


def print_figures(figures: dict) -> None:
    """One aligned line per figure, floats to a few significant digits: what a benchmark prints."""
    width = max((len(k) for k in figures), default=0)
    for k, v in figures.items():
        print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
