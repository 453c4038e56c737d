"""
Main job: the planner node in a subprocess plans the prototype's motion q1 -> q2 -> q3 (Sec. V-B).

    python -m cable_hexapod_planner.ros.main_job [--config FILE] [--rrd PATH] [--legs q1,q2,q3]
                                                 [--timeout S] [--keep-log]

Starts ``cable-hexapod-planner-node`` on the config (default: the shipped robot2_sphere.yaml)
with rerun saving to ``--rrd``, in its own process; DDS discovery stays on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_DOMAIN_ID from the environment or 1 + PID mod 101,
ROS_LOG_DIR a temporary folder).  From this process, a client plans each leg through
``~/plan_path`` -- the first from its named start, the next ones with an empty start (the end
of the previous plan) -- and prints one row per leg: status, planning seconds, charts created,
path cost, minimum tension margin along the path (at rest), trajectory duration (as
trajectory.time_scaling times it) and the minimum tension margin in motion (the check's).
Then it stops the node (SIGINT), which closes the .rrd.  Exit code 0 when every leg was found
and the node shut down cleanly, 1 otherwise, 2 on bad arguments.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from .environment import local_environment
from .interface import PLAN_SERVICE
from ..cli.main import OneLineParser
from ..files.params_file import DEFAULT_CONFIG, shipped_config_path

NODE_SCRIPT = 'cable-hexapod-planner-node'
STARTUP_WAIT = 60.0   # [s] for the node to serve and answer its parameters


def node_command(config: Path, rrd: Path) -> list[str]:
    """Return the node's console script (beside this Python, else on PATH, else ``python -m``)."""
    script = Path(sys.executable).with_name(NODE_SCRIPT)
    found = str(script) if script.exists() else shutil.which(NODE_SCRIPT)
    head = [found] if found else [sys.executable, '-m', 'cable_hexapod_planner.ros.node']
    return head + ['--ros-args', '--params-file', str(config),
                   '-p', 'rerun.mode:=save', '-p', f'rerun.path:={rrd}']


def stop_process(proc: subprocess.Popen, timeout: float = 20.0) -> int:
    """SIGINT, then SIGTERM, then SIGKILL; the exit code."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            break
        proc.send_signal(sig)
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()


def format_table(rows: list[dict]) -> str:
    head = ['leg', 'status', 'seconds', 'charts', 'cost', 'min tension margin [N]',
            'trajectory [s]', 'in motion [N]', 'round trip [s]']

    def num(value: float, fmt: str) -> str:
        return format(value, fmt) if isinstance(value, float) and math.isfinite(value) else '-'

    body = [[r['leg'], r['status'], num(r['seconds'], '.3f'), str(r['charts']),
             num(r['cost'], '.4f'), num(r['margin'], '.4f'), num(r['duration'], '.2f'),
             num(r['dynamic_margin'], '.4g'), num(r['round_trip'], '.2f')]
            for r in rows]
    widths = [max(len(line[k]) for line in [head] + body) for k in range(len(head))]
    return '\n'.join('  '.join(c.ljust(w) for c, w in zip(line, widths)).rstrip()
                     for line in [head] + body)


def _plan_legs(legs: list[str], timeout: float, node: subprocess.Popen) -> tuple[list[dict], str]:
    """Plan each leg through the service; rows and an error text (empty when all answered)."""
    from .client import PlanClient, pose_from_tokens

    client = PlanClient(PLAN_SERVICE, node_name='cable_hexapod_main_job')
    rows: list[dict] = []
    try:
        deadline = time.monotonic() + STARTUP_WAIT
        while not client.wait_for_service(1.0):
            if node.poll() is not None:
                return rows, f'the node exited with code {node.returncode} before serving'
            if time.monotonic() > deadline:
                return rows, f'no service {PLAN_SERVICE} within {STARTUP_WAIT:g} s'
        remote = client.remote_config(max(5.0, deadline - time.monotonic()))  # the same budget
        if remote is None:
            return rows, f"could not read the node's parameters within {STARTUP_WAIT:g} s"
        config, frame = remote
        previous_found = False
        for a, b in zip(legs[:-1], legs[1:]):
            start = None if previous_found else pose_from_tokens([a], config)
            result = client.plan(pose_from_tokens([b], config), start, frame, 0.0, timeout)
            if result is None:
                client.cancel()
                rows.append({'leg': f'{a} -> {b}', 'status': 'client_timeout',
                             'seconds': float('nan'), 'charts': '-', 'cost': float('nan'),
                             'margin': float('nan'), 'duration': float('nan'),
                             'dynamic_margin': float('nan'), 'round_trip': timeout})
                previous_found = False
                continue
            rows.append({'leg': f'{a} -> {b}', 'status': result.status,
                         'seconds': result.number('planning_time'),
                         'charts': result.values.get('charts', '-'),
                         'cost': result.number('cost'),
                         'margin': result.number('min_tension_margin'),
                         'duration': result.number('trajectory_duration'),
                         'dynamic_margin': result.number('min_dynamic_tension_margin'),
                         'round_trip': result.seconds, 'message': result.message})
            previous_found = result.found
        return rows, ''
    finally:
        client.close()


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog='python -m cable_hexapod_planner.ros.main_job',
                           description=__doc__.strip().splitlines()[0])
    parser.add_argument('--config', help=f'params YAML (default: the shipped {DEFAULT_CONFIG})')
    parser.add_argument('--rrd', default='main_job.rrd',
                        help='rerun recording to write (default main_job.rrd)')
    parser.add_argument('--legs', default='q1,q2,q3',
                        help='query names, comma-separated (default q1,q2,q3)')
    parser.add_argument('--timeout', type=float, default=300.0, help='client timeout per leg [s]')
    parser.add_argument('--keep-log', action='store_true', help="print the node's log at the end")
    args = parser.parse_args(argv)
    legs = [q.strip() for q in args.legs.split(',') if q.strip()]
    if len(legs) < 2:
        parser.error('--legs needs at least two query names')
    try:
        config = Path(args.config) if args.config else shipped_config_path(DEFAULT_CONFIG)
    except ValueError as exc:
        parser.error(str(exc))
    if not config.is_file():
        parser.error(f'missing file {config}')
    rrd = Path(args.rrd).resolve()
    rrd.parent.mkdir(parents=True, exist_ok=True)
    if rrd.exists():
        rrd.unlink()

    import rclpy  # the ROS wheels may re-exec Python on import: do it before making anything

    log_dir = tempfile.mkdtemp(prefix='cable_hexapod_main_job_')
    env = local_environment('LOCALHOST')
    env['ROS_LOG_DIR'] = log_dir
    os.environ.update(env)
    node_log = Path(log_dir) / 'node.log'
    print(f"{config.name}: planning {' -> '.join(legs)} through {PLAN_SERVICE} "
          f"(ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, LOCALHOST)", flush=True)
    node = None
    node_code = None
    rows: list[dict] = []
    error = ''
    try:
        with open(node_log, 'w') as log:
            node = subprocess.Popen(node_command(config, rrd), env=env, stdout=log,
                                    stderr=subprocess.STDOUT)
        rclpy.init(args=[sys.argv[0]])
        try:
            rows, error = _plan_legs(legs, args.timeout, node)
        finally:
            rclpy.try_shutdown()
    except KeyboardInterrupt:
        error = 'interrupted'
    finally:
        if node is not None:
            node_code = stop_process(node)
        text = node_log.read_text() if node_log.exists() else ''
        shutil.rmtree(log_dir, ignore_errors=True)
    if rows:
        print(format_table(rows))
        for r in rows:
            if r['status'] != 'found' and r.get('message'):
                print(f"{r['leg']}: {r['message']}")
    ok = bool(rows) and all(r['status'] == 'found' for r in rows) and len(rows) == len(legs) - 1
    if error:
        print(f'error: {error}', file=sys.stderr)
    if node_code not in (0, None):
        print(f'error: the node exited with code {node_code}', file=sys.stderr)
    if rrd.exists() and rrd.stat().st_size > 0:
        print(f'rerun recording: {rrd} ({rrd.stat().st_size} bytes)')
    else:
        print(f'error: no rerun recording at {rrd}', file=sys.stderr)
        ok = False
    if args.keep_log or not ok or node_code not in (0, None):
        print('--- node log ---\n' + text.rstrip(), file=sys.stderr)
    return 0 if ok and not error and node_code == 0 else 1


if __name__ == '__main__':
    raise SystemExit(main())
