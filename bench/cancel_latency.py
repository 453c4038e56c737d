"""
How fast a running plan stops after a cancel request.

The node's ``~/cancel`` calls the same flag: the planning core checks it between chart
expansions and between neighbour clips.

    .venv/bin/python bench/cancel_latency.py [--after SECONDS] [--json FILE]

Each row starts a long plan in a thread, raises the cancel flag after ``--after`` seconds and
prints the time until ``Planner.plan`` returns, with the status it returned.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import threading
import time

from cable_hexapod_planner.cli.plan import planner_for
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.pose_parameters import ConstraintParams

# (config, start, goal, constraint variant, strategy): plans that run for many seconds
ROWS = [
    ('robot2_sphere', 'q2', 'q3', 'sphere-free-torsion', 'bfs'),
    ('robot1_slice', 'q_s', 'q_g', None, 'bfs'),
    ('robot2_sphere', 'q2', 'q3', 'free', 'astar'),
]


def measure(row: tuple, after: float) -> dict:
    name, start, goal, variant, strategy = row
    config = load_config(shipped_config_path(name))
    planner, s, g = planner_for(config, variant, {'strategy': strategy, 'timeout': 300.0,
                                                  'max_charts': 10_000_000},
                                config.queries[start], config.queries[goal])
    constraint = planner.constraint
    raised: list[float] = []
    timer = threading.Timer(after, lambda: raised.append(time.monotonic()))
    timer.start()
    result = planner.plan(ConstraintParams(s), ConstraintParams(g), cancelled=lambda: bool(raised))
    latency = time.monotonic() - raised[0] if raised else float('nan')
    timer.cancel()
    return {'robot': name, 'query': f'{start} -> {goal}', 'variant': variant or 'config',
            'dimension': len(constraint.param_names), 'strategy': strategy,
            'status': result.status.value, 'latency_seconds': latency,
            'charts': result.stats.get('charts_created')}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--after', type=float, default=2.0, help='cancel after this many seconds')
    parser.add_argument('--json', type=Path, default=Path('bench/cancel_latency.json'))
    args = parser.parse_args(argv)
    print(f"{'robot':14} {'query':10} {'variant':20} {'n':>2} {'strategy':8} {'status':10} "
          f"{'latency [ms]':>12} {'charts':>7}")
    runs = []
    for row in ROWS:
        r = measure(row, args.after)
        runs.append(r)
        print(f"{r['robot']:14} {r['query']:10} {r['variant']:20} {r['dimension']:>2} "
              f"{r['strategy']:8} {r['status']:10} {1e3 * r['latency_seconds']:12.1f} "
              f"{r['charts']:>7}",
              flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(runs, indent=1))
    print(f'wrote {args.json}')
    return 0 if all(r['status'] == 'cancelled' for r in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
