"""
Polylines over the two parameters of a map (pure numpy; used by the drawing).

Straight lines, and periodic axes wrapped into the drawn range.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def straight_line(start: np.ndarray, goal: np.ndarray, samples: int = 400) -> np.ndarray:
    """
    Return the straight interpolation start -> goal in parameter space, (samples, k).

    It is the naive path of Sec. V.
    """
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return (1.0 - t) * np.asarray(start, float) + t * np.asarray(goal, float)


def periodic_polyline(points: np.ndarray, periodic: Sequence[bool],
                      ranges: Sequence[tuple[float, float]]) -> np.ndarray:
    """
    Return a polyline (N, 2) for drawing on [x0, x1] x [y0, y1].

    Periodic axes are wrapped into their range.

    Consecutive points are joined the short way round a periodic axis; where that crosses the
    range's edge the line runs to the edge, breaks (a NaN row) and goes on from the opposite edge,
    so nothing is drawn across the plot.
    """
    pts = np.asarray(points, dtype=float)
    if len(pts) == 0:
        return pts.reshape(0, 2)
    unwrapped = pts.copy()
    for k in range(2):
        if periodic[k]:
            lo, hi = ranges[k]
            period = hi - lo
            steps = np.diff(pts[:, k])
            steps = (steps + 0.5 * period) % period - 0.5 * period
            unwrapped[:, k] = ((lo + (pts[0, k] - lo) % period)
                               + np.concatenate([[0.0], np.cumsum(steps)]))
    out = [unwrapped[0]]
    for a, b in zip(unwrapped[:-1], unwrapped[1:]):
        cuts = []  # (t, axis, edge value) where a -> b crosses k * period boundaries
        for k in range(2):
            if not periodic[k]:
                continue
            lo, hi = ranges[k]
            period = hi - lo
            ia, ib = np.floor((a[k] - lo) / period), np.floor((b[k] - lo) / period)
            if ia != ib:
                for j in range(int(min(ia, ib)) + 1, int(max(ia, ib)) + 1):
                    edge = lo + j * period
                    cuts.append(((edge - a[k]) / (b[k] - a[k]), k))
        for t, _ in sorted(cuts):
            c = a + t * (b - a)
            out.extend([c, np.full(2, np.nan), c])
        out.append(b)
    line = np.array(out)
    # shift every piece into the drawn range
    for k in range(2):
        if periodic[k]:
            lo, hi = ranges[k]
            period = hi - lo
            seg_start = 0
            for i in range(len(line) + 1):
                if i == len(line) or np.isnan(line[i, k]):
                    piece = line[seg_start:i, k]
                    if len(piece):
                        mid = 0.5 * (np.min(piece) + np.max(piece))
                        line[seg_start:i, k] = piece - np.floor((mid - lo) / period) * period
                    seg_start = i + 1
    return line


def polyline_pieces(line: np.ndarray) -> list[np.ndarray]:
    """Return the NaN-separated pieces of a polyline, each (n >= 2, 2)."""
    breaks = np.flatnonzero(np.isnan(line[:, 0]))
    pieces = np.split(line, breaks)
    pieces = [p[1:] if i else p for i, p in enumerate(pieces)]
    return [p for p in pieces if len(p) >= 2]


def wrap_points(points: np.ndarray, periodic: Sequence[bool],
                ranges: Sequence[tuple[float, float]]) -> np.ndarray:
    """Points (N, 2) with periodic coordinates wrapped into their drawn range."""
    pts = np.array(points, dtype=float, copy=True)
    for k in range(2):
        if periodic[k]:
            lo, hi = ranges[k]
            pts[:, k] = lo + (pts[:, k] - lo) % (hi - lo)
    return pts
