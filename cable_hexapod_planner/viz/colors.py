"""Colour scales shared by the pictures (rerun, RViz markers): pure numpy."""

from __future__ import annotations

import numpy as np


def margin_colors(margin: np.ndarray, scale: float) -> np.ndarray:
    """Return RGB (..., 3) uint8 from red (margin <= 0) through yellow to green (>= scale)."""
    t = np.clip(np.asarray(margin, float) / scale, 0.0, 1.0)
    red = np.where(t < 0.5, 1.0, 2.0 * (1.0 - t))
    green = np.where(t < 0.5, 2.0 * t, 1.0)
    rgb = np.stack([red, green, np.full_like(t, 0.15)], axis=-1)
    return (255 * rgb).astype(np.uint8)
