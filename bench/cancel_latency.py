"""
How fast a running plan stops after a cancel request.

The node's ``~/cancel`` calls the same flag: the planning core checks it between chart
expansions and between neighbour clips.

    .venv/bin/python bench/cancel_latency.py [--after SECONDS] [--ros-repeats N] [--json FILE]

Each row starts a long plan in a thread, raises the cancel flag after ``--after`` seconds and
prints the time until ``Planner.plan`` returns, with the status it returned.  Then the same
through ROS, as a caller sees it: the node in its own process plans 6-D A* (q2 -> q3 of the
shipped config with constraint.type free), a client calls ``~/cancel`` after ``--after``
seconds and measures the time until the final ``cancelled`` status arrives, ``--ros-repeats``
times (median and max).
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
import numpy as np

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


def measure_ros(after: float, repeats: int) -> dict:
    """Cancel latency through the node's services: ~/cancel sent to the final status received."""
    import os
    import subprocess
    import tempfile

    import rclpy

    from cable_hexapod_planner.ros.client import PlanClient, pose_from_tokens
    from cable_hexapod_planner.ros.environment import local_environment
    from cable_hexapod_planner.ros.interface import PLAN_SERVICE

    env = local_environment('LOCALHOST', base=dict(os.environ,
                                                   ROS_LOG_DIR=tempfile.mkdtemp()))
    os.environ.update(env)
    node = subprocess.Popen([str(Path(sys.executable).with_name('cable-hexapod-planner-node')),
                             '--ros-args', '--params-file', str(shipped_config_path()),
                             '-p', 'constraint.type:=free', '-p', 'planner.strategy:=astar',
                             '-p', 'planner.timeout:=300.0'],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    client = PlanClient(PLAN_SERVICE, node_name='cancel_latency')
    latencies, statuses = [], []
    try:
        if not client.wait_for_service(60.0):
            raise SystemExit('no plan service')
        config, _ = client.remote_config()
        goal, start = (pose_from_tokens([q], config) for q in ('q3', 'q2'))
        for _ in range(repeats):
            pending = client.send(goal, start)
            client.spin(after)
            t_cancel = time.monotonic()
            client.cancel()
            result = client.collect([pending], timeout=120.0)[0]
            statuses.append(result.status if result else 'no answer')
            if result is not None:
                latencies.append(pending.sent + result.seconds - t_cancel)
    finally:
        client.close()
        rclpy.try_shutdown()
        node.send_signal(2)
        node.wait(30)
    ms = 1e3 * np.array(latencies)
    return {'through': 'ROS (client process -> node process)', 'dimension': 6,
            'strategy': 'astar', 'repeats': repeats, 'statuses': statuses,
            'latency_ms_median': float(np.median(ms)), 'latency_ms_max': float(ms.max()),
            'latency_ms': ms.tolist()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--after', type=float, default=2.0, help='cancel after this many seconds')
    parser.add_argument('--ros-repeats', type=int, default=10,
                        help='cancels through ROS (0: none)')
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
    ok = all(r['status'] == 'cancelled' for r in runs)
    if args.ros_repeats > 0:
        ros = measure_ros(args.after, args.ros_repeats)
        runs.append(ros)
        ok = ok and all(s == 'cancelled' for s in ros['statuses'])
        print(f"through ROS, 6-D A*, {ros['repeats']} cancels: median "
              f"{ros['latency_ms_median']:.1f} ms, max {ros['latency_ms_max']:.1f} ms "
              '(~/cancel sent to the final status received)')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(runs, indent=1))
    print(f'wrote {args.json}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
