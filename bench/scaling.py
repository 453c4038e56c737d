"""
How the atlas's cost grows: time per chart and memory against atlas size and dimension.

    .venv/bin/python bench/scaling.py [--radii 0.25,0.125,0.06,0.03,0.025] [--json FILE]

Size: breadth-first exhaustion of the large component of Robot 1's slice (q_g towards a pose
of another component: a proof of non-existence) at finer and finer chart radii, up to about
10^5 charts.  Dimension: the first 400 charts of a breadth-first exploration of Robot 2 from
q2 on the sphere (2-D), with free torsion (3-D) and free-flying (6-D).  Every configuration
runs in its own process (after a warm-up that loads the compiled kernels), and reports wall
seconds per chart, the peak resident memory it added per chart, polytope vertices and
neighbours per chart, and the mean time of a neighbour lookup (Atlas.nearby at two chart
radii, the query add_chart makes) on the finished atlas: a hashed grid, so it should not
grow with the atlas.  The atlas's own cost: without the collision model (whose checks add a
constant per edge, bench/peer.py), so the component is that of the wrench-feasible C-space.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import resource
import subprocess
import sys
import time

import numpy as np
from table1 import UNBOUNDED

SLICE_OTHER_COMPONENT = [2.33, 2.323]
DIMENSION_ROWS = {2: None, 3: 'sphere-free-torsion', 6: 'free'}


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure(kind: str, value: float) -> dict:
    """Measure one configuration, in this process."""
    from cable_hexapod_planner.cli.plan import planner_for
    from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
    from cable_hexapod_planner.model.pose_parameters import ConstraintParams

    if kind == 'size':
        config = load_config(shipped_config_path('robot1_slice'))
        settings = {'strategy': 'bfs', 'chart_radius': value, 'epsilon': value,
                    'max_charts': 400_000, 'timeout': 3600.0,
                    'max_atlas_memory': UNBOUNDED['max_atlas_memory']}
        start, goal, variant = config.queries['q_g'], np.array(SLICE_OTHER_COMPONENT), None
    else:
        config = load_config(shipped_config_path('robot2_sphere'))
        settings = {'strategy': 'bfs', 'max_charts': 400, 'timeout': 3600.0,
                    'max_atlas_memory': UNBOUNDED['max_atlas_memory']}
        start, goal, variant = config.queries['q2'], config.queries['q3'], DIMENSION_ROWS[value]
    warm, s, g = planner_for(config, variant, {**settings, 'max_charts': 5}, start, goal)
    warm.set_collision(None)
    warm.plan(ConstraintParams(s), ConstraintParams(g))
    planner, s, g = planner_for(config, variant, settings, start, goal)
    planner.set_collision(None)
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    result = planner.plan(ConstraintParams(s), ConstraintParams(g))
    seconds = time.perf_counter() - t0
    atlas = planner.atlas
    charts = len(atlas)
    if charts == 0:
        raise SystemExit(f'{kind} {value}: no chart built ({result.status.value}: '
                         f'{result.message})')
    rng = np.random.default_rng(0)
    probes = atlas.centers[rng.integers(charts, size=2000)]
    reach = 2.0 * atlas.params.radius
    t1 = time.perf_counter()
    found = sum(len(atlas.nearby(x, reach)) for x in probes)
    lookup = (time.perf_counter() - t1) / len(probes)
    return {'kind': kind, 'value': value, 'status': result.status.value, 'charts': charts,
            'seconds': seconds, 'ms_per_chart': 1e3 * seconds / charts,
            'added_peak_rss_mb': _rss_mb() - rss0,
            'kb_per_chart': 1024.0 * (_rss_mb() - rss0) / charts,
            'vertices_per_chart': float(np.mean([len(c.domain.vertices) for c in atlas.charts])),
            'neighbours_per_chart': float(np.mean([len(c.neighbours) for c in atlas.charts])),
            'lookup_us': 1e6 * lookup, 'neighbours_found_per_lookup': found / len(probes)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--radii', default='0.25,0.125,0.06,0.03,0.025')
    parser.add_argument('--dimensions', default='2,3,6')
    parser.add_argument('--json', type=Path, default=Path('bench/scaling.json'))
    parser.add_argument('--one', nargs=2, metavar=('KIND', 'VALUE'), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(measure(args.one[0], float(args.one[1]))))
        return 0
    configs = [('size', float(r)) for r in args.radii.split(',') if r]
    configs += [('dimension', float(d)) for d in args.dimensions.split(',') if d]
    rows = []
    header = (f"{'kind':9} {'value':>6} {'status':10} {'charts':>7} {'s':>8} {'ms/chart':>8} "
              f"{'kB/chart':>8} {'vertices':>8} {'neigh.':>6} {'lookup us':>9}")
    print(header)
    print('-' * len(header))
    for kind, value in configs:
        out = subprocess.run([sys.executable, __file__, '--one', kind, str(value)],
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"{kind:9} {value:>6g} {row['status']:10} {row['charts']:>7} {row['seconds']:8.2f} "
              f"{row['ms_per_chart']:8.2f} {row['kb_per_chart']:8.1f} "
              f"{row['vertices_per_chart']:8.1f} {row['neighbours_per_chart']:6.1f} "
              f"{row['lookup_us']:9.1f}", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=1))
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
