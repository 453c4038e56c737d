"""C-space maps of a 2-parameter pose constraint and tension envelopes along paths (Figs. 7 and 8).

The computation (grid poses, classification, det J, path.json reading, polylines on the periodic
axis) is plain numpy; matplotlib is imported only by the drawing functions, so the rest of the
package works without it.

Classes of a pose, as coloured in Fig. 7 (the first that applies):

- LENGTH   (orange): some cable length outside (length_min, length_max)
- TENSION  (blue):   lengths fine, but some tension of the ellipsoid envelope outside
  (tension_min, tension_max), or J singular
- FEASIBLE (green):  in the wrench-feasible C-space (``feasibility.evaluate(...).feasible``)

det J = 0 curves (red) are the zero level set of det J over the whole grid, whatever the
cable limits (the paper: "computed under no constraints on the cable tensions").
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .constraints import ParametricConstraint, SliceConstraint, SphereConstraint
from .feasibility import WrenchFeasibility, evaluate, margin_group
from .orientation import quaternion_to_matrix, so3_distance, tilt_torsion_to_matrix, wrap_angle
from .robot import N_CABLES, HexapodRobot

FEASIBLE, TENSION, LENGTH = 0, 1, 2
CLASS_NAMES: tuple[str, ...] = ("feasible", "tension out of range", "length out of range")
#: RGB colours of the classes (Fig. 7: green, blue, orange), light enough for lines on top
CLASS_COLOURS: tuple[str, ...] = ("#8fd18b", "#9cc3ec", "#f7b77a")
SINGULAR_COLOUR = "#d62728"
#: poses per call of feasibility.evaluate: small batches stay in cache (~4x faster than one call)
CHUNK = 4096
#: tolerance [m, rad] of the check that a path.json's poses lie on the config's constraint
ON_CONSTRAINT_TOL = 1e-4
#: colours of the planned paths (--path files that are not legs of one chain of queries)
PATH_COLOURS: tuple[str, ...] = ("#b2001e", "#5b2a86", "#1f1f1f", "#8c510a", "#01665e")
STRAIGHT_COLOUR = "#1746a2"
GREEK = {"phi": "\u03c6", "theta": "\u03b8", "sigma": "\u03c3", "alpha1": "\u03b11", "alpha2": "\u03b12"}


def require_2d(constraint: ParametricConstraint) -> None:
    """ValueError unless the constraint has exactly two parameters."""
    if getattr(constraint, "dim", None) != 2:
        names = ", ".join(getattr(constraint, "param_names", ())) or "none"
        raise ValueError(f"the map needs a 2-parameter constraint; {type(constraint).__name__} "
                         f"has {len(getattr(constraint, 'param_names', ()))} ({names})")


def param_ranges(constraint: ParametricConstraint) -> tuple[tuple[float, float], tuple[float, float]]:
    """Drawn range of each parameter: its bounds, or [-pi, pi) for an unbounded periodic one."""
    require_2d(constraint)
    out = []
    for k, name in enumerate(constraint.param_names):
        lo, hi = float(constraint.param_lower[k]), float(constraint.param_upper[k])
        if bool(constraint.param_periodic[k]):
            lo, hi = -np.pi, np.pi
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError(f"parameter {name} has no finite range to draw")
        out.append((lo, hi))
    return out[0], out[1]


def grid_axes(constraint: ParametricConstraint, columns: int, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres: columns values of the first parameter, rows of the second."""
    (x0, x1), (y0, y1) = param_ranges(constraint)
    x = x0 + (np.arange(columns) + 0.5) * (x1 - x0) / columns
    y = y0 + (np.arange(rows) + 0.5) * (y1 - y0) / rows
    return x, y


# -- classification ---------------------------------------------------------------------------
def classify(feas: WrenchFeasibility) -> np.ndarray:
    """FEASIBLE / TENSION / LENGTH (int8, shape of the poses) of evaluated poses."""
    lengths = np.concatenate([margin_group(feas.margins, "length_low"),
                              margin_group(feas.margins, "length_high")], axis=-1)
    out = np.full(feas.feasible.shape, TENSION, dtype=np.int8)
    out[feas.feasible] = FEASIBLE
    out[np.any(lengths <= 0.0, axis=-1)] = LENGTH
    return out


def _evaluate_chunk(robot: HexapodRobot, constraint: ParametricConstraint,
                    lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p, tau = constraint.pose(lam)
    feas = evaluate(robot, p, tilt_torsion_to_matrix(tau))
    return classify(feas), np.asarray(feas.det_J, dtype=float)


def classify_params(robot: HexapodRobot, constraint: ParametricConstraint, lam: np.ndarray,
                    workers: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(classes, det J) at constraint parameters lam (..., k), in chunks of CHUNK poses."""
    lam = np.asarray(lam, dtype=float)
    flat = lam.reshape(-1, lam.shape[-1])
    starts = range(0, len(flat), CHUNK)
    workers = workers or min(4, os.cpu_count() or 1)
    if workers > 1 and len(flat) > CHUNK:
        with ThreadPoolExecutor(workers) as pool:  # numpy's linalg releases the GIL
            parts = list(pool.map(lambda s: _evaluate_chunk(robot, constraint, flat[s:s + CHUNK]), starts))
    else:
        parts = [_evaluate_chunk(robot, constraint, flat[s:s + CHUNK]) for s in starts]
    classes = np.concatenate([c for c, _ in parts]) if parts else np.zeros(0, np.int8)
    det = np.concatenate([d for _, d in parts]) if parts else np.zeros(0)
    return classes.reshape(lam.shape[:-1]), det.reshape(lam.shape[:-1])


@dataclass(frozen=True)
class CSpaceMap:
    """A classified grid over the two parameters of a constraint.

    x (columns,) and y (rows,) are cell centres; classes and det_J have shape (rows, columns).
    """

    param_names: tuple[str, str]
    periodic: tuple[bool, bool]
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    x: np.ndarray
    y: np.ndarray
    classes: np.ndarray
    det_J: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.classes.shape

    def counts(self) -> dict[str, int]:
        """Number of cells of each class, by CLASS_NAMES."""
        n = np.bincount(self.classes.ravel(), minlength=len(CLASS_NAMES))
        return {name: int(n[k]) for k, name in enumerate(CLASS_NAMES)}

    def cell_of(self, lam: Sequence[float]) -> tuple[int, int]:
        """(row, column) of the cell holding lam (periodic parameters wrapped)."""
        idx = []
        for k, (axis, (lo, hi)) in enumerate(((self.x, self.x_range), (self.y, self.y_range))):
            v = float(lam[k])
            if self.periodic[k]:
                v = lo + (v - lo) % (hi - lo)
            i = int(np.floor((v - lo) / (hi - lo) * len(axis)))
            idx.append(min(max(i, 0), len(axis) - 1))
        return idx[1], idx[0]

    def class_at(self, lam: Sequence[float]) -> int:
        """Class of the cell holding lam."""
        return int(self.classes[self.cell_of(lam)])


def compute_map(robot: HexapodRobot, constraint: ParametricConstraint, columns: int = 600,
                rows: int | None = None, workers: int | None = None) -> CSpaceMap:
    """Classify a columns x rows grid (rows = columns // 2 by default) of the constraint's parameters."""
    require_2d(constraint)
    rows = max(1, columns // 2) if rows is None else rows
    if columns < 2 or rows < 2:
        raise ValueError(f"the map grid must be at least 2 x 2, got {columns} x {rows}")
    x, y = grid_axes(constraint, columns, rows)
    lam = np.stack(np.meshgrid(x, y), axis=-1)
    classes, det = classify_params(robot, constraint, lam, workers)
    xr, yr = param_ranges(constraint)
    return CSpaceMap(tuple(constraint.param_names), tuple(bool(b) for b in constraint.param_periodic),
                     xr, yr, x, y, classes, det)


# -- paths ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PathDoc:
    """The parts of a path.json that the map draws (arrays over N samples)."""

    source: Path
    params: np.ndarray          # (N, 2)
    s: np.ndarray               # (N,)
    tension_min: np.ndarray     # (N, 6)
    tension_max: np.ndarray     # (N, 6)
    cable_lengths: np.ndarray   # (N, 6)
    start: np.ndarray           # (2,)
    goal: np.ndarray            # (2,)
    status: str
    atlas: dict | None          # params (C, 2), edges (E, 2), expanded (C,), border (C,)


def _field(doc: dict, key: str, shape_tail: tuple[int, ...], name: str, rows: int | None = None) -> np.ndarray:
    if key not in doc:
        raise ValueError(f"{name}: missing {key!r}")
    try:
        arr = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {key!r} must be numbers") from None
    if rows == 1 and arr.shape == shape_tail:
        arr = arr[None]  # a single vector
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail or (rows is not None and len(arr) != rows):
        want = "x".join(["N" if rows is None else str(rows)] + [str(s) for s in shape_tail])
        raise ValueError(f"{name}: {key!r} must be {want} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: {key!r} has non-finite numbers")
    return arr


def load_path(path: str | Path, constraint: ParametricConstraint) -> PathDoc:
    """Read and check a path.json for this (2-parameter) constraint; ValueError on bad input."""
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise ValueError(f"missing file {name}")
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{name} is not a path.json: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{name} is not a path.json: expected a JSON object")
    status = str(doc.get("status", "found"))
    k = constraint.dim
    names = doc.get("constraint")
    if names is not None and not isinstance(names, list):
        raise ValueError(f"{name}: 'constraint' must be the list of parameter names")
    if names is not None and names != list(constraint.param_names):
        raise ValueError(f"{name} was planned on parameters ({', '.join(map(str, names))}), not on this "
                         f"config's ({', '.join(constraint.param_names)}): planned with another config?")
    poses = doc.get("poses")
    if not isinstance(poses, list):
        raise ValueError(f"{name}: missing 'poses'")
    n = len(poses)
    if n == 0:
        raise ValueError(f"{name} holds no path (status {status}: {doc.get('message', '')})")
    params = _field(doc, "params", (k,), name, n)
    s = _field(doc, "path_parameter", (), name, n)
    if np.any(np.diff(s) < 0.0):
        raise ValueError(f"{name}: 'path_parameter' must be non-decreasing")
    t_lo = _field(doc, "tension_min", (N_CABLES,), name, n)
    t_hi = _field(doc, "tension_max", (N_CABLES,), name, n)
    lengths = _field(doc, "cable_lengths", (N_CABLES,), name, n)
    try:
        pos = np.array([q["position"] for q in poses], dtype=float)
        quat = np.array([q["orientation"] for q in poses], dtype=float)
    except (TypeError, KeyError, ValueError):
        raise ValueError(f"{name}: every pose needs 'position' [x, y, z] and 'orientation' [qx, qy, qz, qw]") from None
    if pos.shape != (n, 3) or quat.shape != (n, 4) or not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
        raise ValueError(f"{name}: every pose needs 'position' [x, y, z] and 'orientation' [qx, qy, qz, qw]")
    # the poses must be those of this config's constraint at the stored parameters
    p_c, tau_c = constraint.pose(params)
    dp = float(np.max(np.linalg.norm(pos - p_c, axis=-1)))
    dr = float(np.max(so3_distance(quaternion_to_matrix(quat), tilt_torsion_to_matrix(tau_c))))
    if dp > ON_CONSTRAINT_TOL or dr > ON_CONSTRAINT_TOL:
        raise ValueError(f"{name}: its poses are not this config's {type(constraint).__name__} at its 'params' "
                         f"(errors {dp:.3g} m, {dr:.3g} rad): planned with another config?")
    start = _field(doc, "start", (k,), name, 1)[0] if "start" in doc else params[0]
    goal = _field(doc, "goal", (k,), name, 1)[0] if "goal" in doc else params[-1]
    atlas = None
    if doc.get("atlas") is not None:
        raw = doc["atlas"]
        if not isinstance(raw, dict):
            raise ValueError(f"{name}: 'atlas' must be an object")
        centres = _field(raw, "params", (k,), f"{name} atlas")
        m = len(centres)
        edges = np.asarray(raw.get("edges", []), dtype=float)
        edges = edges.reshape(0, 2) if edges.size == 0 else edges
        if edges.ndim != 2 or edges.shape[1] != 2 or np.any(edges < 0) or np.any(edges >= m) \
                or np.any(edges != np.round(edges)):
            raise ValueError(f"{name}: atlas 'edges' must be pairs of chart indices below {m}")
        flags = {}
        for key in ("expanded", "border"):
            val = np.asarray(raw.get(key, [False] * m), dtype=bool)
            if val.shape != (m,):
                raise ValueError(f"{name}: atlas {key!r} must have one flag per chart ({m})")
            flags[key] = val
        atlas = {"params": centres, "edges": edges.astype(int), **flags}
    return PathDoc(path, params, s, t_lo, t_hi, lengths, start, goal, status, atlas)


def straight_line(start: np.ndarray, goal: np.ndarray, samples: int = 400) -> np.ndarray:
    """The straight interpolation start -> goal in parameter space (the naive path of Sec. V), (samples, k)."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return (1.0 - t) * np.asarray(start, float) + t * np.asarray(goal, float)


def periodic_polyline(points: np.ndarray, periodic: Sequence[bool],
                      ranges: Sequence[tuple[float, float]]) -> np.ndarray:
    """A polyline (N, 2) for drawing on [x0, x1] x [y0, y1], periodic axes wrapped into their range.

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
            unwrapped[:, k] = (lo + (pts[0, k] - lo) % period) + np.concatenate([[0.0], np.cumsum(steps)])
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
    """The NaN-separated pieces of a polyline, each (n >= 2, 2)."""
    breaks = np.flatnonzero(np.isnan(line[:, 0]))
    pieces = np.split(line, breaks)
    pieces = [p[1:] if i else p for i, p in enumerate(pieces)]
    return [p for p in pieces if len(p) >= 2]


def chain_names(paths: Sequence[PathDoc], queries: dict[str, np.ndarray], periodic: Sequence[bool]) -> list[str]:
    """Labels of the start and goal of each path: a config query's name when they match one."""
    def label(lam: np.ndarray) -> str:
        for qname, q in queries.items():
            d = np.asarray(lam, float) - q
            d = np.where(periodic, wrap_angle(d), d)
            if np.all(np.abs(d) < 1e-6):
                return qname
        return "(" + ", ".join(f"{v:.3g}" for v in lam) + ")"

    names = []
    for doc in paths:
        names.append((label(doc.start), label(doc.goal)))
    return names


def query_title(legs: Sequence[tuple[str, str]]) -> str:
    """'q1 -> q2 -> q3' for chained legs, 'a -> b, c -> d' otherwise."""
    parts: list[list[str]] = []
    for a, b in legs:
        if parts and parts[-1][-1] == a:
            parts[-1].append(b)
        else:
            parts.append([a, b])
    return ", ".join(" \u2192 ".join(p) for p in parts)


# -- figures ----------------------------------------------------------------------------------
def _figure(size: tuple[int, int], dpi: int = 100):
    """A pyplot-free Figure (rendered by Agg on savefig: no display, no global backend change)."""
    from matplotlib.figure import Figure

    width, height = size
    if width < 200 or height < 150:
        raise ValueError(f"figure size must be at least 200 x 150 pixels, got {width} x {height}")
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, layout="constrained")
    return fig


def _save(fig, out: str | Path, size: tuple[int, int], dpi: int = 100) -> Path:
    out = Path(out)
    if out.parent and not out.parent.is_dir():
        raise ValueError(f"missing folder {out.parent} for {out}")
    fig.set_size_inches(size[0] / dpi, size[1] / dpi)
    fig.savefig(out, dpi=dpi, format=out.suffix.lstrip(".").lower() or "png")
    return out


def _label(name: str) -> str:
    return GREEK.get(name, name)


def _constraint_caption(constraint: ParametricConstraint) -> str:
    if isinstance(constraint, SliceConstraint):
        p = ", ".join(f"{v:g}" for v in constraint.position)
        return f"slice p = [{p}] m, \u03c3 = {np.degrees(constraint.torsion):.3g}\u00b0"
    if isinstance(constraint, SphereConstraint):
        c = ", ".join(f"{v:g}" for v in constraint.center)
        return f"sphere r_c = [{c}] m, r_s = {constraint.radius:g} m"
    return type(constraint).__name__


def draw_map(cmap: CSpaceMap, out: str | Path, *, title: str, robot: HexapodRobot,
             constraint: ParametricConstraint, queries: dict[str, np.ndarray] | None = None,
             start: np.ndarray | None = None, goal: np.ndarray | None = None,
             paths: Sequence[PathDoc] = (), leg_names: Sequence[tuple[str, str]] = (),
             straight: bool = False, atlas: bool = False, size: tuple[int, int] = (1200, 760)) -> Path:
    """Draw the map (Fig. 7 conventions) with queries, paths, straight lines and atlases; save to out."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig = _figure(size)
    ax = fig.add_subplot()
    (x0, x1), (y0, y1) = cmap.x_range, cmap.y_range
    ranges = (cmap.x_range, cmap.y_range)
    ax.imshow(cmap.classes, origin="lower", extent=(x0, x1, y0, y1), aspect="auto",
              cmap=ListedColormap(CLASS_COLOURS), vmin=-0.5, vmax=len(CLASS_COLOURS) - 0.5,
              interpolation="nearest", zorder=0)
    # det J = 0, with one wrapped column on each side so curves run through a periodic seam
    x, det = cmap.x, cmap.det_J
    if cmap.periodic[0]:
        period = x1 - x0
        x = np.concatenate([[x[-1] - period], x, [x[0] + period]])
        det = np.concatenate([det[:, -1:], det, det[:, :1]], axis=1)
    if np.nanmin(det) < 0.0 < np.nanmax(det):
        ax.contour(x, cmap.y, det, levels=[0.0], colors=SINGULAR_COLOUR, linewidths=1.2, zorder=2)
    counts = cmap.counts()
    total = max(1, sum(counts.values()))
    handles = [Patch(facecolor=CLASS_COLOURS[k], edgecolor="none",
                     label=f"{CLASS_NAMES[k]} ({100.0 * counts[CLASS_NAMES[k]] / total:.0f} %)")
               for k in range(len(CLASS_NAMES))]
    handles.append(Line2D([], [], color=SINGULAR_COLOUR, lw=1.2, label="det J = 0"))

    if atlas:
        shown = False
        for doc in paths:
            if doc.atlas is None:
                continue
            c = doc.atlas["params"]
            segments = []
            for i, j in doc.atlas["edges"]:
                segments += polyline_pieces(periodic_polyline(c[[i, j]], cmap.periodic, ranges))
            ax.add_collection(LineCollection(segments, colors="#2d6a2d", linewidths=0.4, alpha=0.6, zorder=3))
            exp, border = doc.atlas["expanded"], doc.atlas["border"]
            ax.scatter(*c[exp & ~border].T, s=7, color="#1b7a1b", zorder=4, lw=0)
            ax.scatter(*c[~exp & ~border].T, s=7, color="#1f4fbf", zorder=4, lw=0)
            ax.scatter(*c[border].T, s=10, facecolor="none", edgecolor="#222222", lw=0.6, zorder=4)
            shown = True
        if shown:
            handles += [
                Line2D([], [], color="#2d6a2d", lw=0.6, marker="o", ms=3, mfc="#1b7a1b", mec="none",
                       label="atlas: expanded chart"),
                Line2D([], [], ls="none", marker="o", ms=3, mfc="#1f4fbf", mec="none",
                       label="atlas: chart not expanded"),
                Line2D([], [], ls="none", marker="o", ms=4, mfc="none", mec="#222222",
                       label="atlas: chart at the border of C"),
            ]

    segments = [(doc.start, doc.goal) for doc in paths] or (
        [(start, goal)] if start is not None and goal is not None else [])
    if straight and segments:
        for a, b in segments:
            line = straight_line(a, b)
            cls, _ = classify_params(robot, constraint, line, workers=1)
            poly = periodic_polyline(line, cmap.periodic, ranges)
            ax.plot(poly[:, 0], poly[:, 1], color=STRAIGHT_COLOUR, lw=1.6, ls=(0, (5, 3)), zorder=5)
            bad = cls != FEASIBLE
            bad[np.arange(len(bad)) % 8 != 0] = False  # a marker every 8th sample outside C
            if bad.any():
                ax.scatter(*wrap_points(line[bad], cmap.periodic, ranges).T, s=14, color=STRAIGHT_COLOUR,
                           marker="x", lw=0.9, zorder=5)
        handles.append(Line2D([], [], color=STRAIGHT_COLOUR, lw=1.6, ls=(0, (5, 3)), marker="x", ms=4,
                              label="straight interpolation (x: outside C)"))

    chained = len(paths) > 1 and all(leg_names[i][1] == leg_names[i + 1][0] for i in range(len(paths) - 1))
    for i, doc in enumerate(paths):
        colour = PATH_COLOURS[0 if chained else i % len(PATH_COLOURS)]
        poly = periodic_polyline(doc.params, cmap.periodic, ranges)
        ax.plot(poly[:, 0], poly[:, 1], color="white", lw=4.0, alpha=0.8, zorder=6, solid_capstyle="round")
        ax.plot(poly[:, 0], poly[:, 1], color=colour, lw=2.2, zorder=7, solid_capstyle="round")
        if not chained or i == 0:
            label = "planned path" if chained else f"planned {leg_names[i][0]} \u2192 {leg_names[i][1]}"
            handles.append(Line2D([], [], color=colour, lw=2.2, label=label))

    # queries: every named one small, start and goal large
    marks = []
    if start is not None:
        marks.append(("start", start))
    if goal is not None:
        marks.append(("goal", goal))
    for qname, q in (queries or {}).items():
        qx, qy = wrap_points(np.asarray(q, float)[None], cmap.periodic, ranges)[0]
        ax.plot(qx, qy, "o", ms=6, mfc="white", mec="black", mew=1.2, zorder=8, clip_on=False)
        ax.annotate(_query_label(qname), (qx, qy), xytext=(6, 5), textcoords="offset points", fontsize=11,
                    zorder=9, annotation_clip=False,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
    for kind, q in marks:
        qx, qy = wrap_points(np.asarray(q, float)[None], cmap.periodic, ranges)[0]
        style = dict(marker="o", ms=9, mfc="black") if kind == "start" else dict(marker="*", ms=15, mfc="gold")
        ax.plot(qx, qy, ls="none", mec="black", mew=1.0, zorder=8, clip_on=False, **style)
    if start is not None:
        handles.append(Line2D([], [], ls="none", marker="o", ms=8, mfc="black", mec="black", label="start"))
    if goal is not None:
        handles.append(Line2D([], [], ls="none", marker="*", ms=12, mfc="gold", mec="black", label="goal"))

    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel(f"{_label(cmap.param_names[0])} [rad]" + (" (periodic)" if cmap.periodic[0] else ""))
    ax.set_ylabel(f"{_label(cmap.param_names[1])} [rad]")
    _pi_ticks(ax, cmap.x_range, cmap.y_range)
    ax.set_title(title, fontsize=11)
    fig.legend(handles=handles, loc="outside lower center", fontsize=9, frameon=False,
               ncol=min(4, max(2, size[0] // 300), len(handles)))
    return _save(fig, out, size)


def _query_label(name: str) -> str:
    """q_s -> q$_s$, q_s_prime -> q'$_s$, q1 -> q$_1$ (mathtext)."""
    base, _, rest = name.partition("_")
    primes = {"prime": "'", "second": "''"}
    if not rest and len(name) > 1 and name[0].isalpha() and name[1:].isdigit():
        return f"${name[0]}_{{{name[1:]}}}$"
    parts = rest.split("_")
    if parts and parts[-1] in primes and len(parts) >= 2:
        return f"${base}^{{{primes[parts[-1]]}}}_{{{'_'.join(parts[:-1])}}}$"
    return f"${base}_{{{rest}}}$" if rest and rest.isalnum() else name


def wrap_points(points: np.ndarray, periodic: Sequence[bool], ranges: Sequence[tuple[float, float]]) -> np.ndarray:
    """Points (N, 2) with periodic coordinates wrapped into their drawn range."""
    pts = np.array(points, dtype=float, copy=True)
    for k in range(2):
        if periodic[k]:
            lo, hi = ranges[k]
            pts[:, k] = lo + (pts[:, k] - lo) % (hi - lo)
    return pts


def _pi_ticks(ax, xr: tuple[float, float], yr: tuple[float, float]) -> None:
    def ticks(lo: float, hi: float) -> tuple[list[float], list[str]]:
        names = {-1.0: "\u2212\u03c0", -0.75: "\u22123\u03c0/4", -0.5: "\u2212\u03c0/2", -0.25: "\u2212\u03c0/4",
                 0.0: "0", 0.25: "\u03c0/4", 0.5: "\u03c0/2", 0.75: "3\u03c0/4", 1.0: "\u03c0"}
        vals = [k for k in names if lo - 1e-9 <= k * np.pi <= hi + 1e-9]
        return [v * np.pi for v in vals], [names[v] for v in vals]

    ax.set_xticks(*ticks(*xr))
    ax.set_yticks(*ticks(*yr))


def draw_envelope(paths: Sequence[PathDoc], out: str | Path, *, title: str, robot: HexapodRobot,
                  leg_names: Sequence[tuple[str, str]] = (), size: tuple[int, int] = (1200, 760)) -> Path:
    """Tension envelope (f0 -/+ v per cable, inset of Fig. 7) and cable lengths along the paths, with limits."""
    import matplotlib as mpl
    from matplotlib.lines import Line2D

    fig = _figure(size)
    ax_t, ax_l = fig.subplots(2, 1, sharex=True)
    colours = mpl.colormaps["tab10"].colors
    offset = 0.0
    joints = []
    for n, doc in enumerate(paths):
        s = doc.s - doc.s[0] + offset
        for i in range(N_CABLES):
            c = colours[i]
            label = f"cable {i + 1}" if n == 0 else None
            ax_t.fill_between(s, doc.tension_min[:, i], doc.tension_max[:, i], color=c, alpha=0.18, lw=0)
            ax_t.plot(s, doc.tension_min[:, i], color=c, lw=1.1, label=label)
            ax_t.plot(s, doc.tension_max[:, i], color=c, lw=1.1, ls="--")
            ax_l.plot(s, doc.cable_lengths[:, i], color=c, lw=1.3, label=label)
        if n:
            joints.append((offset, leg_names[n][0] if n < len(leg_names) else ""))
        offset = s[-1]
    for ax, lo, hi in ((ax_t, robot.tension_min, robot.tension_max), (ax_l, robot.length_min, robot.length_max)):
        unit = "N" if ax is ax_t else "m"
        for limits, what in ((lo, "min"), (hi, "max")):
            for v in np.unique(limits):
                ax.axhline(v, color="black", lw=1.2, ls="-", zorder=1)
                ax.annotate(f"{what} {v:g} {unit}", (0.0, v), xycoords=("axes fraction", "data"),
                            xytext=(4, 3 if what == "min" else -11), textcoords="offset points", fontsize=8)
        for x, name in joints:
            ax.axvline(x, color="grey", lw=0.8, ls=":")
            ax.annotate(_query_label(name), (x, 0.5), xycoords=("data", "axes fraction"), xytext=(3, 0),
                        textcoords="offset points", fontsize=10, color="dimgrey")
        ax.grid(alpha=0.3)
        ax.margins(x=0)
    t_lo, t_hi = float(robot.tension_min.min()), float(robot.tension_max.max())
    data_t = np.concatenate([np.r_[d.tension_min.ravel(), d.tension_max.ravel()] for d in paths])
    span = max(t_hi, float(data_t.max())) - min(t_lo, float(data_t.min()))
    ax_t.set_ylim(min(t_lo, float(data_t.min())) - 0.05 * span, max(t_hi, float(data_t.max())) + 0.05 * span)
    ax_t.set_ylabel("tension [N]\nf0 \u2212 v (solid), f0 + v (dashed)")
    ax_l.set_ylabel("cable length [m]")
    ax_l.set_xlabel("path parameter s (rotation [rad] + translation / \u03c1)")
    ax_t.set_title(title, fontsize=11)
    ax_t.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9, frameon=False)
    ax_l.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=9, frameon=False,
                handles=ax_l.get_legend_handles_labels()[0]
                + [Line2D([], [], color="black", lw=1.2, label="limits")])
    return _save(fig, out, size)


def map_title(config_name: str, robot: HexapodRobot, constraint: ParametricConstraint, query: str) -> str:
    """'<config>: <robot>, <constraint caption> — query <q>'."""
    text = f"{config_name}: {robot.name}, {_constraint_caption(constraint)}"
    return f"{text}\nquery {query}" if query else text
