"""
Matplotlib figures of C-space maps (Figs. 7 and 8) and tension envelopes against time.

With rerun_recording.py the only drawing code.  Matplotlib is imported inside the functions,
so the package imports without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .polylines import periodic_polyline, polyline_pieces, straight_line, wrap_points
from ..files.path_document import PathDoc
from ..model.collision import CollisionModel
from ..model.constraints import ParametricConstraint, SliceConstraint, SphereConstraint
from ..model.cspace import CLASS_NAMES, classify_params, CSpaceMap, FEASIBLE
from ..model.orientation import wrap_angle
from ..model.robot import HexapodRobot, N_CABLES

#: RGB colours of the classes (Fig. 7: green, blue, orange; collisions: purples and grey), light
#: enough for lines on top
CLASS_COLOURS: tuple[str, ...] = ('#8fd18b', '#9cc3ec', '#f7b77a', '#c7a6e0', '#e3b3d6',
                                  '#9e9e9e')
SINGULAR_COLOUR = '#d62728'
#: colours of the planned paths (--path files that are not legs of one chain of queries)
PATH_COLOURS: tuple[str, ...] = ('#b2001e', '#5b2a86', '#1f1f1f', '#8c510a', '#01665e')
STRAIGHT_COLOUR = '#1746a2'
GREEK = {'phi': '\u03c6', 'theta': '\u03b8', 'sigma': '\u03c3', 'alpha1': '\u03b11',
         'alpha2': '\u03b12'}


def require_matplotlib() -> None:
    """Raise ValueError with the install hint when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401 - imported by the drawing functions when they run
    except ImportError:
        raise ValueError('the map subcommand needs matplotlib: pip install matplotlib') from None


def chain_names(paths: Sequence[PathDoc], queries: dict[str, np.ndarray],
                periodic: Sequence[bool]) -> list[str]:
    """Labels of the start and goal of each path: a config query's name when they match one."""
    def label(lam: np.ndarray) -> str:
        for qname, q in queries.items():
            d = np.asarray(lam, float) - q
            d = np.where(periodic, wrap_angle(d), d)
            if np.all(np.abs(d) < 1e-6):
                return qname
        return '(' + ', '.join(f'{v:.3g}' for v in lam) + ')'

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
    return ', '.join(' \u2192 '.join(p) for p in parts)


# -- figures ----------------------------------------------------------------------------------
def _figure(size: tuple[int, int], dpi: int = 100):
    """
    Return a pyplot-free Figure.

    It is rendered by Agg on savefig: no display, no global backend change.
    """
    from matplotlib.figure import Figure

    width, height = size
    if width < 200 or height < 150:
        raise ValueError(f'figure size must be at least 200 x 150 pixels, got {width} x {height}')
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, layout='constrained')
    return fig


def _save(fig, out: str | Path, size: tuple[int, int], dpi: int = 100) -> Path:
    out = Path(out)
    if out.parent and not out.parent.is_dir():
        raise ValueError(f'missing folder {out.parent} for {out}')
    fig.set_size_inches(size[0] / dpi, size[1] / dpi)
    fig.savefig(out, dpi=dpi, format=out.suffix.lstrip('.').lower() or 'png')
    return out


def _label(name: str) -> str:
    return GREEK.get(name, name)


def _constraint_caption(constraint: ParametricConstraint) -> str:
    if isinstance(constraint, SliceConstraint):
        p = ', '.join(f'{v:g}' for v in constraint.position)
        return f'slice p = [{p}] m, \u03c3 = {np.degrees(constraint.torsion):.3g}\u00b0'
    if isinstance(constraint, SphereConstraint):
        c = ', '.join(f'{v:g}' for v in constraint.center)
        return f'sphere r_c = [{c}] m, r_s = {constraint.radius:g} m'
    return type(constraint).__name__


def draw_map(cmap: CSpaceMap, out: str | Path, *, title: str, robot: HexapodRobot,
             constraint: ParametricConstraint, queries: dict[str, np.ndarray] | None = None,
             start: np.ndarray | None = None, goal: np.ndarray | None = None,
             paths: Sequence[PathDoc] = (), leg_names: Sequence[tuple[str, str]] = (),
             straight: bool = False, atlas: bool = False,
             size: tuple[int, int] = (1200, 760),
             collision: CollisionModel | None = None) -> Path:
    """
    Draw the map (Fig. 7 conventions) and save it to out.

    With queries, paths, straight lines and atlases; ``collision``: the model the map's classes
    used, so that the straight line leaves C where it collides too.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig = _figure(size)
    ax = fig.add_subplot()
    (x0, x1), (y0, y1) = cmap.x_range, cmap.y_range
    ranges = (cmap.x_range, cmap.y_range)
    ax.imshow(cmap.classes, origin='lower', extent=(x0, x1, y0, y1), aspect='auto',
              cmap=ListedColormap(CLASS_COLOURS), vmin=-0.5, vmax=len(CLASS_COLOURS) - 0.5,
              interpolation='nearest', zorder=0)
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
    handles = [Patch(facecolor=CLASS_COLOURS[k], edgecolor='none',
                     label=f'{CLASS_NAMES[k]} ({100.0 * counts[CLASS_NAMES[k]] / total:.0f} %)')
               for k in range(len(CLASS_NAMES)) if k < 3 or counts[CLASS_NAMES[k]]]
    handles.append(Line2D([], [], color=SINGULAR_COLOUR, lw=1.2, label='det J = 0'))

    if atlas:
        shown = False
        for doc in paths:
            if doc.atlas is None:
                continue
            c = doc.atlas['params']
            segments = []
            for i, j in doc.atlas['edges']:
                segments += polyline_pieces(periodic_polyline(c[[i, j]], cmap.periodic, ranges))
            ax.add_collection(LineCollection(segments, colors='#2d6a2d', linewidths=0.4, alpha=0.6,
                                             zorder=3))
            exp, border = doc.atlas['expanded'], doc.atlas['border']
            ax.scatter(*c[exp & ~border].T, s=7, color='#1b7a1b', zorder=4, lw=0)
            ax.scatter(*c[~exp & ~border].T, s=7, color='#1f4fbf', zorder=4, lw=0)
            ax.scatter(*c[border].T, s=10, facecolor='none', edgecolor='#222222', lw=0.6, zorder=4)
            shown = True
        if shown:
            handles += [
                Line2D([], [], color='#2d6a2d', lw=0.6, marker='o', ms=3, mfc='#1b7a1b',
                       mec='none', label='atlas: expanded chart'),
                Line2D([], [], ls='none', marker='o', ms=3, mfc='#1f4fbf', mec='none',
                       label='atlas: chart not expanded'),
                Line2D([], [], ls='none', marker='o', ms=4, mfc='none', mec='#222222',
                       label='atlas: chart at the border of C'),
            ]

    segments = [(doc.start, doc.goal) for doc in paths] or (
        [(start, goal)] if start is not None and goal is not None else [])
    if straight and segments:
        for a, b in segments:
            line = straight_line(a, b)
            cls, _ = classify_params(robot, constraint, line, workers=1, collision=collision)
            poly = periodic_polyline(line, cmap.periodic, ranges)
            ax.plot(poly[:, 0], poly[:, 1], color=STRAIGHT_COLOUR, lw=1.6, ls=(0, (5, 3)),
                    zorder=5)
            bad = cls != FEASIBLE
            bad[np.arange(len(bad)) % 8 != 0] = False  # a marker every 8th sample outside C
            if bad.any():
                ax.scatter(*wrap_points(line[bad], cmap.periodic, ranges).T, s=14,
                           color=STRAIGHT_COLOUR, marker='x', lw=0.9, zorder=5)
        handles.append(Line2D([], [], color=STRAIGHT_COLOUR, lw=1.6, ls=(0, (5, 3)), marker='x',
                              ms=4, label='straight interpolation (x: outside C)'))

    chained = len(paths) > 1 and all(leg_names[i][1] == leg_names[i + 1][0]
                                     for i in range(len(paths) - 1))
    configs = {doc.config for doc in paths}
    for i, doc in enumerate(paths):
        colour = PATH_COLOURS[0 if chained else i % len(PATH_COLOURS)]
        poly = periodic_polyline(doc.params, cmap.periodic, ranges)
        ax.plot(poly[:, 0], poly[:, 1], color='white', lw=4.0, alpha=0.8, zorder=6,
                solid_capstyle='round')
        ax.plot(poly[:, 0], poly[:, 1], color=colour, lw=2.2, zorder=7, solid_capstyle='round')
        if not chained or i == 0:
            label = ('planned path' if chained
                     else f'planned {leg_names[i][0]} \u2192 {leg_names[i][1]}')
            if len(configs) > 1 and doc.config:     # the same query planned with other configs
                label += f' ({Path(doc.config).name})'
            handles.append(Line2D([], [], color=colour, lw=2.2, label=label))

    # queries: every named one small, start and goal large
    marks = []
    if start is not None:
        marks.append(('start', start))
    if goal is not None:
        marks.append(('goal', goal))
    for qname, q in (queries or {}).items():
        qx, qy = wrap_points(np.asarray(q, float)[None], cmap.periodic, ranges)[0]
        ax.plot(qx, qy, 'o', ms=6, mfc='white', mec='black', mew=1.2, zorder=8, clip_on=False)
        ax.annotate(_query_label(qname), (qx, qy), xytext=(6, 5), textcoords='offset points',
                    fontsize=11, zorder=9, annotation_clip=False,
                    bbox={'boxstyle': 'round,pad=0.15', 'fc': 'white', 'ec': 'none',
                          'alpha': 0.7})
    for kind, q in marks:
        qx, qy = wrap_points(np.asarray(q, float)[None], cmap.periodic, ranges)[0]
        style = ({'marker': 'o', 'ms': 9, 'mfc': 'black'} if kind == 'start'
                 else {'marker': '*', 'ms': 15, 'mfc': 'gold'})
        ax.plot(qx, qy, ls='none', mec='black', mew=1.0, zorder=8, clip_on=False, **style)
    if start is not None:
        handles.append(Line2D([], [], ls='none', marker='o', ms=8, mfc='black', mec='black',
                              label='start'))
    if goal is not None:
        handles.append(Line2D([], [], ls='none', marker='*', ms=12, mfc='gold', mec='black',
                              label='goal'))

    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel(f'{_label(cmap.param_names[0])} [rad]'
                  + (' (periodic)' if cmap.periodic[0] else ''))
    ax.set_ylabel(f'{_label(cmap.param_names[1])} [rad]')
    _pi_ticks(ax, cmap.x_range, cmap.y_range)
    ax.set_title(title, fontsize=11)
    fig.legend(handles=handles, loc='outside lower center', fontsize=9, frameon=False,
               ncol=min(4, max(2, size[0] // 300), len(handles)))
    return _save(fig, out, size)


def _query_label(name: str) -> str:
    """q_s -> q$_s$, q_s_prime -> q'$_s$, q1 -> q$_1$ (mathtext)."""
    base, _, rest = name.partition('_')
    primes = {'prime': "'", 'second': "''"}
    if not rest and len(name) > 1 and name[0].isalpha() and name[1:].isdigit():
        return f'${name[0]}_{{{name[1:]}}}$'
    parts = rest.split('_')
    if parts and parts[-1] in primes and len(parts) >= 2:
        return f"${base}^{{{primes[parts[-1]]}}}_{{{'_'.join(parts[:-1])}}}$"
    return f'${base}_{{{rest}}}$' if rest and rest.isalnum() else name


def _pi_ticks(ax, xr: tuple[float, float], yr: tuple[float, float]) -> None:
    def ticks(lo: float, hi: float) -> tuple[list[float], list[str]]:
        names = {-1.0: '\u2212\u03c0', -0.75: '\u22123\u03c0/4', -0.5: '\u2212\u03c0/2',
                 -0.25: '\u2212\u03c0/4', 0.0: '0', 0.25: '\u03c0/4', 0.5: '\u03c0/2',
                 0.75: '3\u03c0/4', 1.0: '\u03c0'}
        vals = [k for k in names if lo - 1e-9 <= k * np.pi <= hi + 1e-9]
        return [v * np.pi for v in vals], [names[v] for v in vals]

    ax.set_xticks(*ticks(*xr))
    ax.set_yticks(*ticks(*yr))


def draw_envelope(paths: Sequence[PathDoc], out: str | Path, *, title: str, robot: HexapodRobot,
                  leg_names: Sequence[tuple[str, str]] = (),
                  size: tuple[int, int] = (1200, 760)) -> Path:
    """
    Draw the tension envelope against time, quasi-static and dynamic side by side.

    Along the timed trajectories of the paths (legs one after the other): left the envelope
    f0 -/+ v of K at rest (Fig. 7's inset), right f -/+ v in motion (the dynamic tensions of
    the checked trajectory), both with the tension limits; below the cable lengths and speeds.
    ValueError if a path has no trajectory.
    """
    import matplotlib as mpl
    from matplotlib.lines import Line2D

    missing = [str(d.source) for d in paths if d.trajectory is None]
    if missing:
        raise ValueError(f'{missing[0]} has no timed trajectory (plan it again: plan --output '
                         'writes one when the timing passes its check)')
    fig = _figure(size)
    axes = fig.subplots(2, 2, sharex=True)
    (ax_qs, ax_dyn), (ax_len, ax_speed) = axes
    ax_dyn.sharey(ax_qs)
    colours = mpl.colormaps['tab10'].colors
    offset = 0.0
    joints = []
    for n, doc in enumerate(paths):
        traj = doc.trajectory
        t = traj.times - traj.times[0] + offset
        for i in range(N_CABLES):
            c = colours[i]
            label = f'cable {i + 1}' if n == 0 else None
            for ax, lo, hi in ((ax_qs, traj.quasi_static_min, traj.quasi_static_max),
                               (ax_dyn, traj.tension_min, traj.tension_max)):
                ax.fill_between(t, lo[:, i], hi[:, i], color=c, alpha=0.18, lw=0)
                ax.plot(t, lo[:, i], color=c, lw=1.1, label=label)
                ax.plot(t, hi[:, i], color=c, lw=1.1, ls='--')
            ax_len.plot(t, traj.cable_lengths[:, i], color=c, lw=1.3, label=label)
            ax_speed.plot(t, traj.cable_speeds[:, i], color=c, lw=1.3)
        if n:
            joints.append((offset, leg_names[n][0] if n < len(leg_names) else ''))
        offset = t[-1]
    limits = ((ax_qs, robot.tension_min, robot.tension_max, 'N'),
              (ax_dyn, robot.tension_min, robot.tension_max, 'N'),
              (ax_len, robot.length_min, robot.length_max, 'm'))
    for ax, lo, hi, unit in limits:
        for values, what in ((lo, 'min'), (hi, 'max')):
            for v in np.unique(values):
                ax.axhline(v, color='black', lw=1.2, ls='-', zorder=1)
                ax.annotate(f'{what} {v:g} {unit}', (0.0, v), xycoords=('axes fraction', 'data'),
                            xytext=(4, 3 if what == 'min' else -11), textcoords='offset points',
                            fontsize=8)
    for ax in axes.ravel():
        for x, name in joints:
            ax.axvline(x, color='grey', lw=0.8, ls=':')
            ax.annotate(_query_label(name), (x, 0.5), xycoords=('data', 'axes fraction'),
                        xytext=(3, 0), textcoords='offset points', fontsize=10, color='dimgrey')
        ax.grid(alpha=0.3)
        ax.margins(x=0)
    t_lo, t_hi = float(robot.tension_min.min()), float(robot.tension_max.max())
    data = np.concatenate([np.r_[d.trajectory.quasi_static_min.ravel(),
                                 d.trajectory.quasi_static_max.ravel(),
                                 d.trajectory.tension_min.ravel(),
                                 d.trajectory.tension_max.ravel()] for d in paths])
    lo, hi = min(t_lo, float(data.min())), max(t_hi, float(data.max()))
    ax_qs.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    ax_qs.set_ylabel('tension [N]\n\u2212 v (solid), + v (dashed)')
    ax_qs.set_title('quasi-static: f0 \u2213 v (K at rest)', fontsize=10)
    ax_dyn.set_title('dynamic: f \u2213 v, f = J\u207b\u00b9 (w0 + w_inertial)', fontsize=10)
    ax_len.set_ylabel('cable length [m]')
    ax_speed.set_ylabel('cable speed [m/s]')
    for ax in (ax_len, ax_speed):
        ax.set_xlabel('time [s]')
    fig.suptitle(title, fontsize=11)
    ax_dyn.legend(loc='upper left', bbox_to_anchor=(1.0, 1.0), fontsize=9, frameon=False,
                  handles=ax_dyn.get_legend_handles_labels()[0]
                  + [Line2D([], [], color='black', lw=1.2, label='limits')])
    return _save(fig, out, size)


def map_title(config_name: str, robot: HexapodRobot, constraint: ParametricConstraint,
              query: str) -> str:
    """'<config>: <robot>, <constraint caption> — query <q>'."""
    text = f'{config_name}: {robot.name}, {_constraint_caption(constraint)}'
    return f'{text}\nquery {query}' if query else text
