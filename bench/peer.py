"""
The planner beside a sampling peer, in one run: Greedy Best-First, A* and OMPL's RRTConnect.

    .venv/bin/pip install -r requirements-bench.txt      # OMPL (benchmark only)
    .venv/bin/python bench/peer.py [--repeats N] [--astar-6d-cap S] [--json FILE] [--only IDS]

Rows: the Table I queries of the issue (Robot 1 q_s -> q_g and theta = 0 -> q_g, Robot 2
q1 -> q2, q2 -> q3 on the sphere, with free torsion (3-D) and free-flying (6-D)), proofs of
non-existence on the two 2-D maps, and queries answered from a kept atlas.  Every repetition
runs every row, and within a row GBF, A* and RRTConnect one after the other (interleaved, so
the shared machine's load falls on all of them alike); times are in-process wall seconds of
one query (a fresh Planner each time; for kept rows, the second query of one Planner), and
the table gives medians and the ratios to RRTConnect's median.

RRTConnect (OMPL 2.0.1 from PyPI) plans on the same model: the constraint's parameters
(periodic ones as SO(2), positions weighted 1/rho as in the planner's metric), a state is
valid when J is regular and every margin is at least the margin floor of its interval (the
planner's C), checked at every 0.001 of the space's extent; the time is that of its first
solution, with no proof of non-existence and no continuity between its checks.  Its state
check is by default the compiled kernel the atlas itself uses (the strongest peer this model
allows); ``--rrt-check numpy`` uses the numpy model (feasibility.evaluate), as the issue's
measurements did.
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
from cable_hexapod_planner.model import kernels
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
import numpy as np

#: id -> (config, start, goal, constraint variant, kind); starts and goals are query names or
#: constraint parameters of the config's constraint
ROWS = {
    'r1_qs_qg': ('robot1_slice', 'q_s', 'q_g', None, 'path'),
    'r1_pole_qg': ('robot1_slice', 'q_s_prime', 'q_g', None, 'path'),
    'r2_q1_q2': ('robot2_sphere', 'q1', 'q2', None, 'path'),
    'r2_q2_q3': ('robot2_sphere', 'q2', 'q3', None, 'path'),
    'r2_q2_q3_3d': ('robot2_sphere', 'q2', 'q3', 'sphere-free-torsion', 'path'),
    'r2_q2_q3_6d': ('robot2_sphere', 'q2', 'q3', 'free', 'path'),
    'no_path_sphere': ('robot2_sphere', [1.571, -0.541], [-0.524, -0.541], None, 'no_path'),
    'no_path_slice_island': ('robot1_slice', [2.33, 2.323], 'q_g', None, 'no_path'),
    'no_path_slice_main': ('robot1_slice', 'q_g', [2.33, 2.323], None, 'no_path'),
    'no_path_slice_strip': ('robot1_slice', [-1.9373, 1.4288], [-1.8893, 1.4725], None,
                            'no_path'),
    'kept_r1_qs_qg': ('robot1_slice', 'q_s', 'q_g', None, 'kept'),
    'kept_r2_q2_q3': ('robot2_sphere', 'q2', 'q3', None, 'kept'),
}


def _query(config, value) -> np.ndarray:
    return config.queries[value] if isinstance(value, str) else np.asarray(value, float)


def _planner(row: tuple, strategy: str, timeout: float):
    name, start, goal, variant = row[:4]
    config = load_config(shipped_config_path(name))
    return planner_for(config, variant, {'strategy': strategy, 'timeout': timeout,
                                         'max_charts': 10_000_000},
                       _query(config, start), _query(config, goal))


def run_ours(row: tuple, strategy: str, timeout: float) -> dict:
    planner, start, goal = _planner(row, strategy, timeout)
    start, goal = ConstraintParams(start), ConstraintParams(goal)
    if row[4] == 'kept':  # build the atlas first, then time the query answered from it
        planner.plan(start, goal)
    t0 = time.perf_counter()
    result = planner.plan(start, goal)
    seconds = time.perf_counter() - t0
    return {'status': result.status.value, 'seconds': seconds,
            'charts': result.stats.get('charts_created'),
            'kept_atlas': result.stats.get('kept_atlas'),
            'cost': result.cost if result.success else None}


def run_rrtconnect(row: tuple, timeout: float, seed: int, check: str = 'kernel') -> dict:
    from ompl import base as ob, geometric as og, util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed)
    planner, start, goal = _planner(row, 'gbf', timeout)
    con, m = planner.constraint, planner.manifold
    model, widths = kernels.RobotArrays(planner.robot), m.ranges
    floor = planner.settings.margin_floor
    lower, upper = np.array(con.param_lower, float), np.array(con.param_upper, float)
    space = ob.CompoundStateSpace()
    unbounded = ~np.isfinite(lower) | ~np.isfinite(upper)
    lower = np.where(unbounded, np.minimum(start, goal) - 0.2, lower)  # positions, in metres
    upper = np.where(unbounded, np.maximum(start, goal) + 0.2, upper)
    if 'theta' in con.param_names:  # the free-flying tilt: one cover of SO(3)
        k = con.param_names.index('theta')
        lower[k], upper[k] = 0.0, np.pi
    for k, periodic in enumerate(con.param_periodic):
        if periodic:
            space.addSubspace(ob.SO2StateSpace(), 1.0)
        else:
            sub = ob.RealVectorStateSpace(1)
            bounds = ob.RealVectorBounds(1)
            bounds.setLow(float(lower[k]))
            bounds.setHigh(float(upper[k]))
            sub.setBounds(bounds)
            space.addSubspace(sub, float(m.lam_scale[k]))
    periodic = list(con.param_periodic)

    def read(state) -> np.ndarray:
        return np.array([state[k].value if periodic[k] else state[k][0]
                         for k in range(len(periodic))])

    def valid(state) -> bool:
        p, tau = con.pose(read(state)[None])
        if check == 'numpy':
            ev = evaluate(planner.robot, p, tilt_torsion_to_matrix(tau))
            return bool(ev.feasible[0] and np.all(ev.margins[0] / widths >= floor))
        margins, det = kernels.margins_many(model, p, tau)
        return bool(det[0] != 0.0 and np.all(margins[0] / widths >= floor))

    def state_of(lam: np.ndarray):
        state = space.allocState()
        for k, value in enumerate(lam):
            if periodic[k]:
                state[k].value = float((value + np.pi) % (2 * np.pi) - np.pi)
            else:
                state[k][0] = float(value)
        return state

    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(valid)
    setup.setStartAndGoalStates(state_of(start), state_of(goal))
    setup.getSpaceInformation().setStateValidityCheckingResolution(0.001)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    t0 = time.perf_counter()
    solved = setup.solve(timeout)
    seconds = time.perf_counter() - t0
    exact = bool(solved) and setup.haveExactSolutionPath()
    return {'status': 'found' if exact else 'timeout', 'seconds': seconds}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--timeout', type=float, default=120.0, help='per run [s]')
    parser.add_argument('--astar-6d-cap', type=float, default=60.0,
                        help='cap of the 6-D A* row [s] (the goal: 60 s; the paper: > 6000 s)')
    parser.add_argument('--json', type=Path, default=Path('bench/peer.json'))
    parser.add_argument('--only', help='comma-separated row ids')
    parser.add_argument('--rrt-check', choices=('kernel', 'numpy'), default='kernel',
                        help="RRTConnect's state check: the compiled kernel the atlas uses "
                             '(default, ~10 us) or feasibility.evaluate (numpy, ~150 us)')
    args = parser.parse_args(argv)
    chosen = args.only.split(',') if args.only else list(ROWS)
    runs: dict[str, dict[str, list[dict]]] = {r: {} for r in chosen}
    # load the compiled kernels and OMPL once, outside every timing
    run_ours(ROWS['r2_q1_q2'], 'gbf', args.timeout)
    run_rrtconnect(ROWS['r2_q1_q2'], args.timeout, seed=0)
    for rep in range(args.repeats):
        for rid in chosen:
            row = ROWS[rid]
            entrants = ['gbf', 'astar'] + (['rrtconnect'] if row[4] == 'path' else [])
            for who in entrants:
                if who == 'rrtconnect':
                    out = run_rrtconnect(row, args.timeout, 1 + rep, args.rrt_check)
                else:
                    six_d_astar = row[3] == 'free' and who == 'astar'
                    out = run_ours(row, who, args.astar_6d_cap if six_d_astar else args.timeout)
                runs[rid].setdefault(who, []).append(out)
                print(f"rep {rep + 1} {rid:22} {who:10} {out['status']:10} "
                      f"{out['seconds']:8.3f} s", file=sys.stderr, flush=True)
    table = []
    header = (f"{'row':22} {'GBF s':>8} {'A* s':>8} {'RRTC s':>8} {'GBF/RRTC':>9} "
              f"{'A*/RRTC':>8}  status (GBF, A*, RRTC)")
    print(header)
    print('-' * len(header))
    for rid in chosen:
        med = {who: statistics.median(r['seconds'] for r in rs) for who, rs in runs[rid].items()}
        statuses = {who: sorted({r['status'] for r in rs}) for who, rs in runs[rid].items()}
        rrtc = med.get('rrtconnect')
        ratio = {who: (med[who] / rrtc if rrtc else None) for who in ('gbf', 'astar')}
        table.append({'row': rid, 'config': ROWS[rid][0], 'kind': ROWS[rid][4],
                      'median_seconds': med, 'ratio_to_rrtconnect': ratio,
                      'statuses': statuses, 'runs': runs[rid]})

        def fmt(value, digits=3):
            return '-' if value is None else f'{value:.{digits}f}'
        print(f"{rid:22} {fmt(med['gbf']):>8} {fmt(med['astar']):>8} {fmt(rrtc):>8} "
              f"{fmt(ratio['gbf'], 2):>9} {fmt(ratio['astar'], 2):>8}  "
              f"{'/'.join(statuses['gbf'])}, {'/'.join(statuses['astar'])}, "
              f"{'/'.join(statuses.get('rrtconnect', ['-']))}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({'repeats': args.repeats, 'rrt_check': args.rrt_check,
                                     'rows': table}, indent=1))
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
