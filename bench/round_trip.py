"""
Kept-atlas queries through the node: the service round trip when start and goal are charted.

    .venv/bin/python bench/round_trip.py [--requests 40] [--json FILE]

For each shipped robot: ``cable-hexapod-planner cover`` charts the component of a query into an
atlas file, ``cable-hexapod-planner-node`` starts from it in its own process (LOCALHOST
discovery, a ROS_DOMAIN_ID of its own, ``planner.atlas_file``), and a client in this process
sends ``--requests`` plan requests one after the other, cycling through the config's queries
of that component (two warm-up requests first).  Each is answered from the kept atlas (the
node's ``charts`` value is 0).  Prints, per robot, the round trip seen by the client (request
sent to answer received) and the node's own times for the request (``request_time``: plan,
time-optimal timing and the independent check), planning (``planning_time``) and timing
(``timing_time``), as medians and 90th percentiles [ms], and writes the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile

import numpy as np

BIN = Path(sys.executable).parent
#: config -> the query whose component is covered, and the queries cycled through (on Robot 1,
#: q_s_prime and q_s_second are one pose: theta = 0)
CASES = {'robot2_sphere': ('q2', ['q1', 'q2', 'q3']),
         'robot1_slice': ('q_g', ['q_s', 'q_g', 'q_s_prime', 'q_g'])}


def client_run(config_name: str, queries: list[str], requests: int) -> list[dict]:
    """Send the requests one at a time; one row per answered request."""
    import rclpy

    from cable_hexapod_planner.ros.client import PlanClient, pose_from_tokens
    from cable_hexapod_planner.ros.interface import PLAN_SERVICE

    rclpy.init()
    client = PlanClient(PLAN_SERVICE, node_name=f'round_trip_{os.getpid()}')
    rows = []
    try:
        if not client.wait_for_service(60.0):
            raise SystemExit('no service')
        config, _ = client.remote_config()
        poses = {q: pose_from_tokens([q], config) for q in queries}
        pairs = [(queries[i % len(queries)], queries[(i + 1) % len(queries)])
                 for i in range(requests + 2)]
        for k, (start, goal) in enumerate(pairs):
            result = client.plan(poses[goal], poses[start], timeout=120.0)
            if result is None or k < 2:
                continue
            values = result.values
            rows.append({'config': config_name, 'start': start, 'goal': goal,
                         'status': result.status, 'round_trip': result.seconds,
                         **{name: float(values[name]) for name in
                            ('request_time', 'planning_time', 'timing_time', 'charts',
                             'samples', 'trajectory_points') if name in values}})
    finally:
        client.close()
        rclpy.try_shutdown()
    return rows


def _stats(values: list[float]) -> dict[str, float]:
    arr = 1e3 * np.asarray(values)
    return {'median_ms': float(np.median(arr)), 'p90_ms': float(np.percentile(arr, 90))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--requests', type=int, default=40)
    parser.add_argument('--json', type=Path, default=Path('bench/round_trip.json'))
    args = parser.parse_args(argv)

    from cable_hexapod_planner.files.params_file import shipped_config_path
    from cable_hexapod_planner.ros.environment import local_environment

    work = Path(tempfile.mkdtemp(prefix='cable_hexapod_round_trip_'))
    env = local_environment('LOCALHOST', base=dict(os.environ, ROS_LOG_DIR=str(work)))
    report = {}
    for name, (covered, queries) in CASES.items():
        config = shipped_config_path(name)
        atlas = work / f'{name}.npz'
        subprocess.run([str(BIN / 'cable-hexapod-planner'), 'cover', '--config', str(config),
                        '--start', covered, '--out', str(atlas)], check=True,
                       capture_output=True, text=True)
        node_log = open(work / f'{name}_node.log', 'w')
        node = subprocess.Popen([str(BIN / 'cable-hexapod-planner-node'), '--ros-args',
                                 '--params-file', str(config), '-p',
                                 f'planner.atlas_file:={atlas}'],
                                env=env, stdout=node_log, stderr=subprocess.STDOUT)
        try:
            out = subprocess.run([sys.executable, __file__, '--client', name,
                                  '--requests', str(args.requests)],
                                 env=env, capture_output=True, text=True, check=True)
        finally:
            node.send_signal(2)
            node.wait(30)
            node_log.close()
        rows = [json.loads(line) for line in out.stdout.splitlines() if line.startswith('{')]
        found = [r for r in rows if r['status'] == 'found']
        report[name] = {
            'requests': len(rows), 'found': len(found),
            'new_charts': int(sum(r.get('charts', 0) for r in rows)),
            **{key: _stats([r[key] for r in found])
               for key in ('round_trip', 'request_time', 'planning_time', 'timing_time')},
            'rows': rows}
    print(f"{'config':14} {'found':>7} {'charts':>6}  round trip / in the node / planning / "
          'timing: median (p90) ms')
    for name, r in report.items():
        cells = '  '.join(f"{r[k]['median_ms']:6.1f} ({r[k]['p90_ms']:6.1f})"
                          for k in ('round_trip', 'request_time', 'planning_time',
                                    'timing_time'))
        print(f"{name:14} {r['found']:>3}/{r['requests']:<3} {r['new_charts']:>6}  {cells}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1))
    print(f'wrote {args.json}')
    return 0


def _client_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--client')
    parser.add_argument('--requests', type=int)
    args = parser.parse_args(argv)
    for row in client_run(args.client, CASES[args.client][1], args.requests):
        print(json.dumps(row), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(_client_main(sys.argv[1:]) if '--client' in sys.argv else main())
