"""
Table I of the paper, reproduced: the seven planning queries with Greedy Best-First and A*.

    .venv/bin/python bench/table1.py [--repeats N] [--astar-6d-cap SECONDS] [--json FILE]
                                     [--only ROWS] [--strategies gbf,astar]

Prints one row per query and strategy beside the paper's seconds (MacBook Pro, C, 2.66 GHz)
and the median of OMPL's RRTConnect measured on this machine (pointwise checks, no proof of
non-existence), and writes every run to JSON: status, seconds, charts, path cost in the row's
metric, minimum tension margin along the path.  Times are medians over the repeats; the planner
is deterministic, so repeats only smooth out the machine.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import statistics
import sys
import time

from cable_hexapod_planner.cli.plan import planner_for
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.search import Strategy

#: the benches measure time: a request's chart and memory budgets are lifted (the timeouts
#: bound the 6-D A* rows, about 2 MiB of polytope a chart)
UNBOUNDED = {'max_charts': 10_000_000, 'max_atlas_memory': 1e7}
# (config, start, goal, constraint variant, paper GBF [s], paper A* [s], RRTConnect median [s])
ROWS = [
    ('robot1_slice', 'q_s', 'q_g', None, 29, 62, 0.55),
    ('robot1_slice', 'q_s_prime', 'q_g', None, 6, 12, None),
    ('robot1_slice', 'q_s_second', 'q_g', None, 5, 9, None),
    ('robot2_sphere', 'q1', 'q2', None, 12, 2, None),
    ('robot2_sphere', 'q2', 'q3', None, 30, 14, 0.29),
    ('robot2_sphere', 'q2', 'q3', 'sphere-free-torsion', 56, 166, 0.32),
    ('robot2_sphere', 'q2', 'q3', 'free', 40, 6000, 0.10),
]


def run_row(row: tuple, strategy: str, timeout: float) -> dict:
    name, start, goal, variant = row[:4]
    config = load_config(shipped_config_path(name))
    planner, s, g = planner_for(config, variant, {'strategy': strategy, 'timeout': timeout,
                                                  **UNBOUNDED},
                                config.queries[start], config.queries[goal])
    constraint = planner.constraint
    t0 = time.perf_counter()
    result = planner.plan(ConstraintParams(s), ConstraintParams(g))
    seconds = time.perf_counter() - t0
    stats = result.stats
    return {
        'robot': name, 'query': f'{start} -> {goal}',
        'variant': variant or 'constraint of the config',
        'dimension': len(constraint.param_names), 'strategy': strategy,
        'status': result.status.value, 'seconds': seconds,
        'search_seconds': stats.get('search_time'), 'charts': stats.get('charts_created'),
        'cost': result.cost if result.success else None,
        'cost_metric': planner.cost_function(Strategy(strategy)).name,
        'min_tension_margin': result.path.min_tension_margin if result.path is not None else None,
        'samples': len(result.path) if result.path is not None else 0,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--timeout', type=float, default=300.0, help='per run [s]')
    parser.add_argument('--astar-6d-cap', type=float, default=900.0,
                        help='cap for the 6-D A* row [s] (the paper: > 6000 s)')
    parser.add_argument('--json', type=Path, default=Path('bench/table1.json'))
    parser.add_argument('--only', help='comma-separated row numbers (1-7) to run')
    parser.add_argument('--strategies', default='gbf,astar', help='comma-separated, of gbf, astar')
    args = parser.parse_args(argv)
    chosen = {int(i) for i in args.only.split(',')} if args.only else set(range(1, 8))
    runs = []
    header = (f"{'#':>2} {'robot':14} {'query':22} {'n':>2} {'strat':5} {'status':16} {'s':>8} "
              f"{'paper s':>8} {'RRTC s':>7} {'charts':>7} {'cost':>8} {'min T [N]':>9}")
    print(header)
    print('-' * len(header))
    for number, row in enumerate(ROWS, 1):
        if number not in chosen:
            continue
        for strategy, paper in (('gbf', row[4]), ('astar', row[5])):
            if strategy not in args.strategies.split(','):
                continue
            six_d_astar = row[3] == 'free' and strategy == 'astar'
            repeats = 1 if six_d_astar else args.repeats
            timeout = args.astar_6d_cap if six_d_astar else args.timeout
            results = [run_row(row, strategy, timeout) for _ in range(repeats)]
            seconds = statistics.median(r['seconds'] for r in results)
            best = results[0]
            best['seconds_median'] = seconds
            best['repeats'] = repeats
            best['paper_seconds'] = paper
            best['rrtconnect_median_seconds'] = row[6]
            runs.append(best)
            query = best['query'] + ('' if row[3] is None else f' ({row[3]})')
            cost = '-' if best['cost'] is None else f"{best['cost']:.4f}"
            margin = ('-' if best['min_tension_margin'] is None
                      else f"{best['min_tension_margin']:.4f}")
            paper_s = f"{'>' if six_d_astar else ''}{paper}"
            rrt = '-' if row[6] is None else f'{row[6]:.2f}'
            print(f"{number:>2} {best['robot']:14} {query:22.22} {best['dimension']:>2} "
                  f"{strategy:5} {best['status']:16} {seconds:8.2f} {paper_s:>8} {rrt:>7} "
                  f"{best['charts']:>7} {cost:>8} {margin:>9}", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(runs, indent=1))
    print(f'wrote {args.json}')
    return 0 if all(r['status'] == 'found' for r in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
