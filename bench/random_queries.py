"""
Random queries inside one component: every strategy must find a path, and its timing must pass.

    .venv/bin/python bench/random_queries.py [--pairs 30] [--seed 5] [--points centres|interior]
                                             [--kept] [--constraint KIND] [--json FILE]

Per config (Robot 1's slice from q_g, Robot 2's sphere from q2): ``cover`` charts the
wrench-feasible component, then pairs of its collision-free chart centres (``--points
interior``: of collision-free points drawn uniformly over the centres' range of parameters and
kept where a chart of the component covers them, so start and goal are no chart's centre) are
drawn at random and each pair is planned afresh (a new planner, the config's settings and
collision model; ``--kept``: all of them from the covered atlas, as a node started from a
``cover`` file answers them) with A* and Greedy Best-First.  ``--constraint
sphere-free-torsion``: the same on Robot 2's 3-D component (the sphere with sigma free, Table
I's 3-D row), the only config of the two with a sphere.  Start and goal lie in one
component, so ``no_path`` is a wrong answer; each found path is then timed and checked as the
node does (:func:`...planning.timing.time_and_check`, with the config's dynamics and winch
limits), and anything but ``timed`` is a trajectory the node would not publish.  Prints the
counts and every failure, writes them to JSON, exits 1 if anything failed.  Not a timing: the
machine's speed does not enter.
"""

from __future__ import annotations

import argparse
from collections import Counter
import json
from pathlib import Path
import sys

from cable_hexapod_planner.cli.plan import planner_for
from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model.dynamics import PlatformDynamics
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.timing import time_and_check
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
import numpy as np

#: config -> the query whose component is covered
CONFIGS = {'robot1_slice': 'q_g', 'robot2_sphere': 'q2'}
STRATEGIES = ('astar', 'gbf')
#: --constraint: the variants a component is covered on here (2-D, 3-D), and the configs with them
COVERABLE = {'sphere': ('robot2_sphere',), 'sphere-free-torsion': ('robot2_sphere',),
             'slice': ('robot1_slice',)}


def collision_free(planner, x: np.ndarray) -> np.ndarray:
    """Tell which points of M (rows) are collision-free."""
    p, tau = planner.manifold.pose(x)
    return planner.collision.query(p, tilt_torsion_to_matrix(tau)).collision_free


def waypoints(config, kind: str | None, anchor: str, points: str, count: int,
              rng) -> tuple[Planner, np.ndarray]:
    """
    Return the planner that covered the component of anchor and collision-free points of it.

    ``centres``: all its chart centres; ``interior``: ``count`` points drawn uniformly over the
    centres' range of parameters, kept where a chart of the covered component covers them.
    """
    cover, lam = planner_for(config, kind, {'max_charts': 20_000}, config.queries[anchor])
    result = cover.cover(ConstraintParams(lam))
    if result.status.value != 'covered':
        raise RuntimeError(f'{anchor}: {result.message}')
    m, centres = cover.manifold, cover.atlas.centers
    if points == 'centres':
        return cover, m.params(centres)[collision_free(cover, centres)]
    lo, hi = m.params(centres).min(axis=0), m.params(centres).max(axis=0)
    found: list[np.ndarray] = []
    while len(found) < count:
        x, _, ok = m.lift_many_with_jacobian(lo + (hi - lo) * rng.random((4 * count, len(lo))))
        x = x[ok][collision_free(cover, x[ok])]
        found += [m.params(y) for y in x
                  if m.in_bounds(y) and cover.atlas.chart_covering(y) is not None]
    return cover, np.array(found[:count])


def run(name: str, pairs: int, seed: int, points: str = 'centres', kept: bool = False,
        kind: str | None = None) -> dict:
    """
    Plan and time ``pairs`` random pairs of one config with every strategy.

    Each afresh, or (``kept``) all from the covered atlas, kept from one query to the next; on
    the config's constraint, or its variant ``kind``.
    """
    config = load_config(shipped_config_path(name))
    params = read_parameters(shipped_config_path(name))
    body = PlatformDynamics.from_parameters(params)
    limits = TrajectoryLimits.from_parameters(params)
    rng = np.random.default_rng(seed)
    cover, candidates = waypoints(config, kind, CONFIGS[name], points, 2 * pairs, rng)
    counts: Counter = Counter()
    failures = []
    new_charts = 0
    for k in range(pairs):
        start, goal = candidates[rng.choice(len(candidates), 2, replace=False)]
        for strategy in STRATEGIES:
            planner = cover if kept else planner_for(config, kind, {'timeout': 120.0})[0]
            result = planner.plan(ConstraintParams(start), ConstraintParams(goal),
                                  strategy=strategy)
            new_charts += result.stats.get('charts_created', 0) if kept else 0
            outcome = result.status.value
            if result.success:
                timed = time_and_check(config.robot, body, result.path, planner.constraint,
                                       limits, collision=planner.collision)
                outcome, message = f'found, {timed.status}', timed.message
            else:
                message = result.message
            counts[f'{strategy}: {outcome}'] += 1
            if outcome != 'found, timed':
                failures.append({'pair': k, 'strategy': strategy, 'start': start.tolist(),
                                 'goal': goal.tolist(), 'outcome': outcome, 'message': message})
            print(f'{name} pair {k + 1}/{pairs} {strategy}: {outcome}', file=sys.stderr,
                  flush=True)
    return {'points': points, 'kept': kept, 'constraint': kind or "the config's",
            'charts': len(cover.atlas), 'candidates': len(candidates), 'pairs': pairs,
            'counts': dict(sorted(counts.items())), 'failures': failures,
            **({'new_charts': new_charts} if kept else {})}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--pairs', type=int, default=30)
    parser.add_argument('--seed', type=int, default=5)
    parser.add_argument('--points', choices=('centres', 'interior'), default='centres')
    parser.add_argument('--kept', action='store_true')
    parser.add_argument('--constraint', choices=sorted(COVERABLE),
                        help="a variant of the configs' constraints (only the configs that "
                             'define it)')
    parser.add_argument('--json', type=Path, help='default: bench/random_queries.json, '
                        'bench/random_queries_KIND.json with --constraint KIND')
    args = parser.parse_args(argv)
    names = COVERABLE[args.constraint] if args.constraint else CONFIGS
    out = {'seed': args.seed, 'points': args.points, 'kept': args.kept,
           'constraint': args.constraint,
           'configs': {n: run(n, args.pairs, args.seed, args.points, args.kept, args.constraint)
                       for n in names}}
    path = args.json or Path('bench/random_queries'
                             + (f'_{args.constraint}' if args.constraint else '') + '.json')
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    for name, res in out['configs'].items():
        kind = 'chart centres' if res['points'] == 'centres' else 'covered points'
        print(f"{name} ({res['constraint']} constraint, {res['charts']} charts): "
              f"{res['pairs']} pairs of {res['candidates']} collision-free {kind}"
              + (f", from the kept atlas (new charts: {res['new_charts']})" if args.kept else ''))
        for key, count in res['counts'].items():
            print(f'  {key:40} {count}')
        for f in res['failures']:
            print(f"  pair {f['pair']} {f['strategy']}: {f['outcome']}: {f['message']}")
    print(f'wrote {path}')
    return 1 if any(res['failures'] for res in out['configs'].values()) else 0


if __name__ == '__main__':
    sys.exit(main())
