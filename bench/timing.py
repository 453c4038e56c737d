"""
Quasi-static vs time-optimal timing of the planned paths, with the inertia of the platform.

    .venv/bin/python bench/timing.py [--repeats N] [--json FILE] [--limits configured|today|both]

Plans in-process the main job's legs (Robot 2, q1 -> q2 and q2 -> q3, with the config's
strategy, as the node does), Table I's paths (Greedy Best-First, as bench/table1.py; the 6-D
row too) and Table I's row 1 again with a 9 mrad rotation step (500 samples: the size of the
50 ms goal), then times each path twice through planning/timing.py, the node's flow:

- ``quasi_static``: today's timing (cubic Hermite knots at the path's samples), replayed by the
  independent check (forward kinematics of the winch lengths at >= 1 kHz, the platform's motion
  from the cable rates, the inertial wrench) to see whether it leaves the limits in motion;
- ``time_optimal``: TOPP-RA (planning/time_optimal.py), then the same check.

Per path: durations, the worst dynamic tension margin of each (the smallest of f - v - f_min,
f_max - f - v over the motion, and of the nominal f alone), what the quasi-static replay
violates, and the time to parameterise (median and minimum over the repeats of this process's
CPU time, which the other jobs of a shared machine disturb less than the wall clock, and the
median wall clock).  Limits: ``configured`` those of the shipped
configs (estimates, see there), ``today`` the placeholders before issue 10 (0.1 m/s,
0.25 m/s^2).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
import statistics
import sys
import time

from cable_hexapod_planner.cli.plan import planner_for
from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model.dynamics import PlatformDynamics
from cable_hexapod_planner.model.feasibility import MARGIN_NAMES
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.timing import time_and_check, time_path, TimedPath
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
import numpy as np

#: the winch limits before issue 10 (placeholders)
TODAY = {'trajectory.max_speed': 0.1, 'trajectory.max_acceleration': 0.25}
#: the size of the parameterisation goal [samples] and the goal [ms]
GOAL_SAMPLES, GOAL_MS = 500, 50.0

# (label, config, start, goal, constraint variant, planner overrides)
ROWS = [
    ('main q1->q2', 'robot2_sphere', 'q1', 'q2', None, {}),
    ('main q2->q3', 'robot2_sphere', 'q2', 'q3', None, {}),
    ('T1 #1', 'robot1_slice', 'q_s', 'q_g', None, {'strategy': 'gbf'}),
    ('T1 #2', 'robot1_slice', 'q_s_prime', 'q_g', None, {'strategy': 'gbf'}),
    ('T1 #3', 'robot1_slice', 'q_s_second', 'q_g', None, {'strategy': 'gbf'}),
    ('T1 #4', 'robot2_sphere', 'q1', 'q2', None, {'strategy': 'gbf'}),
    ('T1 #5', 'robot2_sphere', 'q2', 'q3', None, {'strategy': 'gbf'}),
    ('T1 #6', 'robot2_sphere', 'q2', 'q3', 'sphere-free-torsion', {'strategy': 'gbf'}),
    ('T1 #7 (6-D)', 'robot2_sphere', 'q2', 'q3', 'free', {'strategy': 'gbf'}),
    ('T1 #1, 9 mrad', 'robot1_slice', 'q_s', 'q_g', None,
     {'strategy': 'gbf', 'max_rotation_step': 0.009}),
]


def _margins(timed: TimedPath, robot) -> dict:
    """Return the worst dynamic margins of a replay: of f -/+ v, of f alone, and where."""
    replay = timed.check.replay
    m = replay.dynamic.margins[:, :12]
    k, j = np.unravel_index(int(np.argmin(m)), m.shape)
    f = replay.dynamic.tensions
    nominal = float(min((f - robot.tension_min).min(), (robot.tension_max - f).min()))
    below = m.min(axis=1) <= 0.0
    spent = float(np.gradient(replay.times)[below].sum())
    return {'worst_dynamic_tension_margin': float(m[k, j]),
            'worst_at': f'{MARGIN_NAMES[j]} at {replay.times[k]:.2f} s',
            'worst_nominal_tension_margin': nominal, 'seconds_outside': spent,
            'peak_speed': timed.check.peak_speed,
            'peak_acceleration': timed.check.peak_acceleration,
            'max_ik_error_between_knots': timed.check.max_ik_error}


def _violations(timed: TimedPath, limits: TrajectoryLimits, margins: dict) -> str:
    """Return what a replay leaves: tension margins < 0, winch speeds or accelerations."""
    out = []
    if margins['worst_dynamic_tension_margin'] <= 0:
        out.append(f"tension {margins['worst_dynamic_tension_margin'] * 1e3:.1f} mN for "
                   f"{margins['seconds_outside'] * 1e3:.0f} ms")
    if timed.check.peak_speed > limits.speed_limit.max() * (1 + 1e-9):
        out.append(f'speed {timed.check.peak_speed:.3f} m/s')
    if timed.check.peak_acceleration > limits.acceleration_limit.max() * (1 + 1e-9):
        out.append(f'acc {timed.check.peak_acceleration:.3f} m/s^2')
    return ', '.join(out) or 'none'


def run_row(row: tuple, limits_override: dict, repeats: int) -> dict:
    """Plan one row, time it both ways and check both; a dict for the JSON."""
    label, name, start, goal, variant, overrides = row
    config = load_config(shipped_config_path(name))
    planner, s, g = planner_for(config, variant, overrides, config.queries[start],
                                config.queries[goal])
    plan = planner.plan(ConstraintParams(s), ConstraintParams(g))
    if not plan.success:
        return {'row': label, 'robot': name, 'status': plan.status.value}
    params = {**read_parameters(shipped_config_path(name)), **limits_override}
    body = PlatformDynamics.from_parameters(params)
    limits = TrajectoryLimits.from_parameters(params)
    robot, path, constraint = config.robot, plan.path, planner.constraint
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        time_path(robot, body, path, constraint, limits)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    c0 = time.process_time()
    timed = time_and_check(robot, body, path, constraint, limits)
    check_cpu = time.process_time() - c0 - statistics.median(cpu)
    quasi = time_and_check(robot, body, path, constraint,
                           dataclasses.replace(limits, time_scaling='quasi_static'))
    q_margins = _margins(quasi, robot)
    out = {
        'row': label, 'robot': name, 'query': f'{start} -> {goal}',
        'variant': variant or 'constraint of the config', 'planner': overrides,
        'samples': len(path), 'static_min_tension_margin': path.min_tension_margin,
        'max_speed': limits.max_speed, 'max_acceleration': limits.max_acceleration,
        'mass': body.mass,
        'quasi_static': {'status': quasi.status, 'duration': quasi.timing.trajectory.duration,
                         'violations': _violations(quasi, limits, q_margins), **q_margins},
        'time_optimal': {'status': timed.status, 'message': timed.message,
                         'parameterise_cpu_ms_median': 1e3 * statistics.median(cpu),
                         'parameterise_cpu_ms_min': 1e3 * min(cpu),
                         'parameterise_wall_ms_median': 1e3 * statistics.median(wall),
                         'iterations': timed.timing.stats.get('iterations'),
                         'topp_ra_ms': [1e3 * x for x in
                                        timed.timing.stats.get('topp_ra_seconds', [])]},
    }
    if timed.check is not None:
        out['time_optimal'].update(check_cpu_ms=1e3 * check_cpu)
        traj = timed.timing.trajectory
        out['time_optimal'].update(
            duration=traj.duration, knots=len(traj), check_ok=timed.check.ok,
            check_reason=timed.check.reason,
            corridor_deviation=timed.timing.stats.get('corridor_deviation'),
            optimal_duration=timed.timing.stats.get('optimal_duration'),
            **_margins(timed, robot))
    return out


def _table(runs: list[dict], title: str) -> str:
    head = ['row', 'robot', 'n', 'QS [s]', 'TO [s]', 'TO/QS', 'QS worst f -/+ v margin [mN]',
            'QS worst f [mN]', 'QS replay leaves', 'TO worst f -/+ v margin [mN]', 'TO check',
            'TO param CPU [ms] median (min)', 'it']
    lines = [title, '', '| ' + ' | '.join(head) + ' |', '|' + ' --- |' * len(head)]
    for r in runs:
        if 'quasi_static' not in r:
            lines.append(f"| {r['row']} | {r['robot']} | plan {r['status']} |")
            continue
        q, o = r['quasi_static'], r['time_optimal']
        timed = 'duration' in o
        to_s = f"{o['duration']:.2f}" if timed else o['status']
        ratio = f"{o['duration'] / q['duration']:.2f}" if timed else '-'
        to_m = f"{o['worst_dynamic_tension_margin'] * 1e3:.3f}" if timed else '-'
        chk = 'ok' if o.get('check_ok') else o.get('check_reason', o['status'])
        lines.append(
            f"| {r['row']} | {r['robot']} | {r['samples']} | {q['duration']:.2f} | {to_s} | "
            f"{ratio} | {q['worst_dynamic_tension_margin'] * 1e3:.2f} | "
            f"{q['worst_nominal_tension_margin'] * 1e3:.2f} | {q['violations']} | {to_m} | "
            f"{chk} | {o['parameterise_cpu_ms_median']:.0f} "
            f"({o['parameterise_cpu_ms_min']:.0f}) | {o['iterations']} |")
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--json', type=Path, default=Path('bench/timing.json'))
    parser.add_argument('--limits', choices=('configured', 'today', 'both'), default='both')
    args = parser.parse_args(argv)
    sets = {'configured': {}, 'today': TODAY}
    chosen = list(sets) if args.limits == 'both' else [args.limits]
    doc, ok = {'today': TODAY, 'goal': {'samples': GOAL_SAMPLES, 'ms': GOAL_MS}}, True
    for key in chosen:
        runs = [run_row(row, sets[key], args.repeats) for row in ROWS]
        doc[key] = runs
        first = next(r for r in runs if 'max_speed' in r)
        title = (f"limits: {key} (max_speed {first['max_speed'][0]:g} m/s, max_acceleration "
                 f"{first['max_acceleration'][0]:g} m/s^2)")
        print(_table(runs, title), flush=True)
        print()
        ok &= all(r.get('time_optimal', {}).get('check_ok', False) for r in runs)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1, default=float))
    print(f'wrote {args.json}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
