"""
The planner beside a sampling peer, in one run: Greedy Best-First, A* and OMPL's RRTConnect.

    .venv/bin/pip install -r requirements-bench.txt      # OMPL (benchmark only)
    .venv/bin/python bench/peer.py [--repeats N] [--collisions shipped|off] [--astar-6d-cap S]
                                   [--json FILE] [--only IDS]

Rows: the Table I queries of the issue (Robot 1 q_s -> q_g and theta = 0 -> q_g, Robot 2
q1 -> q2, q2 -> q3 on the sphere, with free torsion (3-D) and free-flying (6-D)), proofs of
non-existence on the two 2-D maps, and queries answered from a kept atlas.  Every repetition
runs every row, and within a row GBF, A* and both RRTConnect peers one after the other
(interleaved, so the shared machine's load falls on all of them alike); times are in-process
wall seconds of one query (a fresh Planner each time, the compiled kernels loaded once before
any timing; the 6-D A* in a forked child, since the gigabytes it holds by its cap would slow
the rows after it), and the table gives medians and the ratios to each peer's median.

RRTConnect (OMPL 2.0.1 from PyPI) plans on the same model: the constraint's parameters
(periodic ones as SO(2), positions weighted 1/rho as in the planner's metric), a state is
valid when J is regular, every margin is at least the margin floor of its interval (the
planner's C) and, with the shipped collision model, the pose is collision-free; states are
checked at every 0.001 of the space's extent, and the time is that of its first solution, with
no proof of non-existence and no continuity between its checks.  Two peers, in the same run:
``rrtc`` checks a state's pose and margins in one compiled call, the kernel of the atlas's own
edge checks (conditioned_kernels.on_one_side at one point: the strongest point check this
model allows), ``rrtc_numpy`` with the numpy model (feasibility.evaluate), as the issue's
measurements did.  Both peers then query the collision model for the pose (compiled from the
parameters), as the planner's verification does (its cable-cable and cable-platform distances
compiled, model/collision_kernels.py).

Kept rows: ``cover`` charts the component of a query (not timed), then each of the config's
queries in that component is planned once from it, in turn (start and goal in charts already
built); every repetition covers anew.  Planning, path drawing, smoothing and verification are
timed, as ``stats.wall_time`` has them.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from pathlib import Path
import statistics
import sys
import time

from cable_hexapod_planner.cli.plan import planner_for
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.manifold.conditioned_kernels import ManifoldArrays, on_one_side
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.kernels import constraint_pose, rotation
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
import numpy as np
from table1 import UNBOUNDED

#: Robot 1's slice, a pose in another component than q_g (collision-free), and Robot 2's sphere,
#: two poses in different components of its lower lobes (an independent grid says so, with and
#: without the shipped collision model: test/test_planner.py, test/test_atlas_files.py)
SLICE_ISLAND, SPHERE_ISLANDS = [0.8378, 2.0885], ([1.5708, -0.781], [-0.5236, -0.781])
#: id -> (config, start, goal, constraint variant, kind); starts and goals are query names or
#: constraint parameters of the config's constraint
ROWS = {
    'r1_qs_qg': ('robot1_slice', 'q_s', 'q_g', None, 'path'),
    'r1_pole_qg': ('robot1_slice', 'q_s_prime', 'q_g', None, 'path'),
    'r2_q1_q2': ('robot2_sphere', 'q1', 'q2', None, 'path'),
    'r2_q2_q3': ('robot2_sphere', 'q2', 'q3', None, 'path'),
    'r2_q2_q3_3d': ('robot2_sphere', 'q2', 'q3', 'sphere-free-torsion', 'path'),
    'r2_q2_q3_6d': ('robot2_sphere', 'q2', 'q3', 'free', 'path'),
    'no_path_sphere': ('robot2_sphere', *SPHERE_ISLANDS, None, 'no_path'),
    'no_path_slice_island': ('robot1_slice', SLICE_ISLAND, 'q_g', None, 'no_path'),
    'no_path_slice_main': ('robot1_slice', 'q_g', SLICE_ISLAND, None, 'no_path'),
    'kept_robot1': ('robot1_slice', 'q_g', ['q_s', 'q_g', 'q_s_prime', 'q_g', 'q_s_second'],
                    None, 'kept'),
    'kept_robot2': ('robot2_sphere', 'q2', ['q1', 'q2', 'q3', 'q1'], None, 'kept'),
}
PEERS = ('rrtc', 'rrtc_numpy')


def _query(config, value) -> np.ndarray:
    return config.queries[value] if isinstance(value, str) else np.asarray(value, float)


def _planner(row: tuple, strategy: str, timeout: float, collisions: bool, *waypoints):
    config = load_config(shipped_config_path(row[0]))
    planner, *lams = planner_for(config, row[3], {'strategy': strategy, 'timeout': timeout,
                                                  **UNBOUNDED},
                                 *(_query(config, w) for w in waypoints))
    if not collisions:
        planner.set_collision(None)
    return planner, lams


def run_ours(row: tuple, strategy: str, timeout: float, collisions: bool) -> list[dict]:
    """Plan one row: one entry, or one per kept query."""
    if row[4] == 'kept':
        planner, lams = _planner(row, strategy, timeout, collisions, row[1], *row[2])
        planner.cover(ConstraintParams(lams[0]))
        legs = list(zip(lams[1:-1], lams[2:]))
    else:
        planner, (start, goal) = _planner(row, strategy, timeout, collisions, row[1], row[2])
        legs = [(start, goal)]
    out = []
    for start, goal in legs:
        t0 = time.perf_counter()
        result = planner.plan(ConstraintParams(start), ConstraintParams(goal))
        out.append({'status': result.status.value, 'seconds': time.perf_counter() - t0,
                    'charts': result.stats.get('charts_created'),
                    'kept_atlas': result.stats.get('kept_atlas'),
                    'cost': result.cost if result.success else None})
    return out


def run_apart(row: tuple, strategy: str, timeout: float, collisions: bool) -> list[dict]:
    """
    Return run_ours in a forked child process.

    A 6-D A* holds gigabytes of polytopes by its cap; freed in this process, that memory
    slowed the rows run after it by up to half.
    """
    with multiprocessing.get_context('fork').Pool(1) as pool:
        return pool.apply(run_ours, (row, strategy, timeout, collisions))


def run_rrtconnect(row: tuple, timeout: float, seed: int, check: str,
                   collisions: bool) -> dict:
    from ompl import base as ob, geometric as og, util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed)
    planner, (start, goal) = _planner(row, 'gbf', timeout, collisions, row[1], row[2])
    con, m = planner.constraint, planner.manifold
    arrays = ManifoldArrays(planner.robot, con, m.lam_scale, m.rho, m.ranges, m.slack_weight,
                            m.periodic)
    floor, collision = planner.settings.margin_floor, planner.collision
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

    at_lam, no_step = np.zeros(1), np.zeros(len(periodic))
    p, tau, d_pose = np.empty(3), np.empty(3), np.empty((6, len(periodic)))
    rot, unused = np.empty((3, 3)), np.empty((3, 3, 3))

    def valid(state) -> bool:
        lam = read(state)
        if check == 'rrtc_numpy':
            pose, angles = con.pose(lam[None])
            ev = evaluate(planner.robot, pose, tilt_torsion_to_matrix(angles))
            ok = bool(ev.feasible[0] and np.all(ev.margins[0] / m.ranges >= floor))
        else:   # the pose and its margins in one compiled call, as the atlas's edge checks
            ok = on_one_side(arrays, lam, no_step, at_lam, floor)
        if not ok or collision is None:
            return ok
        constraint_pose(arrays.kind, arrays.prm, lam, p, tau, d_pose)     # compiled, as above
        rotation(tau, rot, unused, False)
        return bool(collision.query(p[None], rot[None]).collision_free[0])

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


def _fmt(value, digits=3) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--timeout', type=float, default=120.0, help='per run [s]')
    parser.add_argument('--astar-6d-cap', type=float, default=60.0,
                        help='cap of the 6-D A* row [s] (the goal: 60 s; the paper: > 6000 s)')
    parser.add_argument('--collisions', choices=('shipped', 'off'), default='shipped',
                        help="the configs' collision model (default), or none: the wrench-"
                             'feasible C of the paper and of the issue')
    parser.add_argument('--json', type=Path, default=Path('bench/peer.json'))
    parser.add_argument('--only', help='comma-separated row ids')
    args = parser.parse_args(argv)
    collisions = args.collisions == 'shipped'
    chosen = args.only.split(',') if args.only else list(ROWS)
    runs: dict[str, dict[str, list[dict]]] = {r: {} for r in chosen}
    # load the compiled kernels and OMPL once, outside every timing
    run_ours(ROWS['r2_q1_q2'], 'gbf', args.timeout, collisions)
    for peer in PEERS:
        run_rrtconnect(ROWS['r2_q1_q2'], args.timeout, 0, peer, collisions)
    for rep in range(args.repeats):
        for rid in chosen:
            row = ROWS[rid]
            for who in ['gbf', 'astar'] + (list(PEERS) if row[4] == 'path' else []):
                if who in PEERS:
                    out = [run_rrtconnect(row, args.timeout, 1 + rep, who, collisions)]
                else:
                    six_d_astar = row[3] == 'free' and who == 'astar'
                    out = (run_apart(row, who, args.astar_6d_cap, collisions) if six_d_astar
                           else run_ours(row, who, args.timeout, collisions))
                runs[rid].setdefault(who, []).extend(out)
                print(f'rep {rep + 1} {rid:22} {who:10} '
                      + ' '.join(f"{o['status']} {o['seconds']:.3f}s" for o in out),
                      file=sys.stderr, flush=True)
    table = []
    header = (f"{'row':22} {'GBF s':>8} {'A* s':>8} {'RRTC s':>8} {'RRTCnp s':>8} "
              f"{'GBF/RRTC':>9} {'A*/RRTC':>8} {'GBF/np':>7} {'A*/np':>7}  status (GBF, A*)")
    print(f'collisions: {args.collisions}; medians of {args.repeats} (kept rows: of every '
          'query of every repetition)')
    print(header)
    print('-' * len(header))
    for rid in chosen:
        med = {who: statistics.median(r['seconds'] for r in rs) for who, rs in runs[rid].items()}
        statuses = {who: sorted({r['status'] for r in rs}) for who, rs in runs[rid].items()}
        ratio = {f'{who}/{peer}': (med[who] / med[peer] if peer in med else None)
                 for who in ('gbf', 'astar') for peer in PEERS}
        table.append({'row': rid, 'config': ROWS[rid][0], 'kind': ROWS[rid][4],
                      'median_seconds': med, 'ratios': ratio, 'statuses': statuses,
                      'runs': runs[rid]})
        print(f"{rid:22} {_fmt(med['gbf']):>8} {_fmt(med['astar']):>8} "
              f"{_fmt(med.get('rrtc')):>8} {_fmt(med.get('rrtc_numpy')):>8} "
              f"{_fmt(ratio['gbf/rrtc'], 2):>9} {_fmt(ratio['astar/rrtc'], 2):>8} "
              f"{_fmt(ratio['gbf/rrtc_numpy'], 2):>7} {_fmt(ratio['astar/rrtc_numpy'], 2):>7}  "
              f"{'/'.join(statuses['gbf'])}, {'/'.join(statuses['astar'])}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({'repeats': args.repeats, 'collisions': args.collisions,
                                     'rows': table}, indent=1))
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
