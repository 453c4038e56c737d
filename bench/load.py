"""
Load on the planner node: many mixed requests from several processes, every one answered.

    .venv/bin/python bench/load.py [--requests 10000] [--workers 4] [--batch 50] [--json FILE]

Starts ``cable-hexapod-planner-node`` on the shipped config in its own process (LOCALHOST
discovery, a ROS_DOMAIN_ID of its own), then ``--workers`` client processes send
``--requests`` requests in all, ``--batch`` at a time (a burst each), cycling through kinds:
valid plans between the config's queries (kept atlas after the first), malformed goals (NaN,
a non-unit quaternion, positions beyond reach, off the constraint), an empty start, a wrong
frame and a bad tolerance.  Prints answers and losses, the statuses, latency percentiles per
kind (request sent to answer received) and the node's resident memory before and after, and
writes the JSON.  Exit code 0 when every request was answered.
"""

from __future__ import annotations

import argparse
from collections import Counter
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

BIN = Path(sys.executable).parent
#: request kinds: (name, goal query or raw pose, start query or None for an empty start, frame,
#: tolerance)
NAN = float('nan')
KINDS = [
    ('valid', 'q2', 'q1', 'base', 0.0),
    ('valid_back', 'q1', 'q2', 'base', 0.0),
    ('nan_goal', ([NAN, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0]), 'q1', 'base', 0.0),
    ('not_unit', ([0.0, 0.0, 0.3], [0.0, 0.0, 0.5, 1.0]), 'q1', 'base', 0.0),
    ('beyond_reach', ([1e15, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0]), 'q1', 'base', 0.0),
    ('off_constraint', ([0.0, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0]), 'q1', 'base', 0.0),
    ('empty_start', 'q3', None, 'base', 0.0),
    ('wrong_frame', 'q3', 'q1', 'map', 0.0),
    ('bad_tolerance', 'q3', 'q1', 'base', -1.0),
]


def _rss_kib(pid: int) -> int:
    """Resident set size of a process [KiB] (Linux /proc)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise RuntimeError(f'no VmRSS for process {pid}')


def worker(count: int, batch: int, offset: int) -> None:
    """One client process: ``count`` requests, ``batch`` at a time; one JSON line each."""
    import rclpy

    from cable_hexapod_planner.ros.client import PlanClient, pose_from_tokens
    from cable_hexapod_planner.ros.interface import PLAN_SERVICE

    rclpy.init()
    client = PlanClient(PLAN_SERVICE, node_name=f'load_worker_{os.getpid()}')
    try:
        if not client.wait_for_service(60.0):
            raise SystemExit('no service')
        config, _ = client.remote_config()

        def pose(item):
            if item is None:
                return None
            if isinstance(item, str):
                return pose_from_tokens([item], config)
            return np.array(item[0]), np.array(item[1])

        sent = 0
        k = offset
        while sent < count:
            name, goal, start, frame, tolerance = KINDS[k % len(KINDS)]
            n = min(batch, count - sent)
            results = client.plan_many([(pose(goal), pose(start))] * n, frame, tolerance, 300.0)
            for r in results:
                print(json.dumps({'kind': name, 'status': r.status if r else 'lost',
                                  'seconds': r.seconds if r else None}), flush=True)
            sent += n
            k += 1
    finally:
        client.close()
        rclpy.try_shutdown()


def _percentiles(seconds: list[float]) -> dict[str, float]:
    arr = np.array(seconds) * 1e3
    return {f'p{q}': float(np.percentile(arr, q)) for q in (50, 90, 99)} | {
        'max': float(arr.max())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--requests', type=int, default=10_000)
    parser.add_argument('--workers', type=int, default=4)
    parser.add_argument('--batch', type=int, default=50)
    parser.add_argument('--json', type=Path, default=Path('bench/load.json'))
    parser.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--count', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--offset', type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.count, args.batch, args.offset)
        return 0

    from cable_hexapod_planner.files.params_file import shipped_config_path
    from cable_hexapod_planner.ros.environment import local_environment

    log_dir = tempfile.mkdtemp(prefix='cable_hexapod_load_')
    env = local_environment('LOCALHOST', base=dict(os.environ, ROS_LOG_DIR=log_dir))
    node_log = open(Path(log_dir) / 'node.log', 'w')
    node = subprocess.Popen([str(BIN / 'cable-hexapod-planner-node'), '--ros-args',
                             '--params-file', str(shipped_config_path())],
                            env=env, stdout=node_log, stderr=subprocess.STDOUT)
    try:
        warm = subprocess.run([str(BIN / 'cable-hexapod-plan'), '--start', 'q1', '--goal', 'q2',
                               '--wait', '60'], env=env, capture_output=True, text=True)
        if warm.returncode != 0:
            raise SystemExit(f'warm-up plan failed: {warm.stdout}{warm.stderr}')
        rss_before = _rss_kib(node.pid)
        share = [args.requests // args.workers + (i < args.requests % args.workers)
                 for i in range(args.workers)]
        t0 = time.monotonic()
        workers = [subprocess.Popen([sys.executable, __file__, '--worker', '--count', str(n),
                                     '--batch', str(args.batch), '--offset', str(i)],
                                    env=env, stdout=subprocess.PIPE, text=True)
                   for i, n in enumerate(share)]
        rows = []
        for proc in workers:
            out, _ = proc.communicate()
            rows += [json.loads(line) for line in out.splitlines() if line.startswith('{')]
        elapsed = time.monotonic() - t0
        rss_after = _rss_kib(node.pid)
    finally:
        node.send_signal(2)
        node.wait(30)
        node_log.close()
    answered = [r for r in rows if r['status'] != 'lost']
    report = {
        'requests': args.requests, 'workers': args.workers, 'batch': args.batch,
        'answered': len(answered), 'lost': args.requests - len(answered),
        'seconds': elapsed, 'statuses': dict(Counter(r['status'] for r in rows)),
        'latency_ms': {kind[0]: _percentiles([r['seconds'] for r in answered
                                              if r['kind'] == kind[0]]) for kind in KINDS
                       if any(r['kind'] == kind[0] for r in answered)},
        'latency_ms_all': _percentiles([r['seconds'] for r in answered]),
        'rss_kib_before': rss_before, 'rss_kib_after': rss_after,
        'rss_growth_mib': (rss_after - rss_before) / 1024.0,
    }
    print(f"{report['requests']} requests from {args.workers} processes in bursts of "
          f"{args.batch}: {report['answered']} answered, {report['lost']} lost, "
          f'{elapsed:.1f} s')
    print('statuses: ' + ', '.join(f'{k} {v}' for k, v in sorted(report['statuses'].items())))
    print(f"{'kind':16} {'p50 ms':>8} {'p90 ms':>8} {'p99 ms':>8} {'max ms':>8}")
    for kind, p in {**report['latency_ms'], 'all': report['latency_ms_all']}.items():
        print(f"{kind:16} {p['p50']:8.1f} {p['p90']:8.1f} {p['p99']:8.1f} {p['max']:8.1f}")
    print(f'node RSS {rss_before / 1024:.1f} MiB -> {rss_after / 1024:.1f} MiB '
          f"({report['rss_growth_mib']:+.1f} MiB)")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1))
    print(f'wrote {args.json}')
    return 0 if report['lost'] == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
