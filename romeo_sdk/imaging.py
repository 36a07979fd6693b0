"""Pictures for people: false-colour depth, PNG writing."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def depth_to_colour(depth: np.ndarray, near: float, far: float) -> np.ndarray:
    """Turbo-coloured depth (near = red... far = blue), black where invalid; RGB uint8."""
    import cv2

    d = np.nan_to_num(depth, nan=far)
    norm = np.clip((far - d) / (far - near), 0, 1)
    bgr = cv2.applyColorMap((norm * 255).astype(np.uint8), cv2.COLORMAP_TURBO)
    bgr[~np.isfinite(depth)] = 0
    return bgr[:, :, ::-1].copy()


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    import cv2

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1])):
        raise OSError(f"could not write {path}")
    return path
