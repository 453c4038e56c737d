"""
``check``: wrench feasibility and collisions of one pose.

Lengths, f0, v_ii and the four margins per cable; the least distance of each kind of collision
and its pair (the config's collision model).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from .collision_text import collision_json, collision_lines
from .pose_tokens import parse_waypoint
from ..files.params_file import DEFAULT_CONFIG, load_config, shipped_config_path
from ..model.feasibility import (binding_constraint, evaluate, margin_group, MARGIN_GROUPS,
                                 WrenchFeasibility)
from ..model.orientation import matrix_to_tilt_torsion
from ..model.parameters import PlannerConfig
from ..model.pose_parameters import waypoint_pose
from ..model.robot import ModelError, N_CABLES
from ..planning.status import ExitCode

_UNITS = {'tension_low': 'N', 'tension_high': 'N', 'length_low': 'm', 'length_high': 'm'}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'check', help='wrench feasibility and collisions of one pose',
        description='Wrench feasibility and collision distances of one pose (exit 0 feasible '
                    'and collision-free, 1 not, 2 bad input).')
    parser.add_argument('--config', help=f'planner YAML (default: the shipped {DEFAULT_CONFIG})')
    pose = parser.add_mutually_exclusive_group(required=True)
    pose.add_argument('--pose', nargs=7, metavar=('X', 'Y', 'Z', 'QX', 'QY', 'QZ', 'QW'),
                      help='position (m) and unit quaternion of the platform')
    pose.add_argument('--tt', nargs=3, metavar=('PHI', 'THETA', 'SIGMA'),
                      help='tilt-and-torsion angles (rad) at the position the constraint gives '
                           "them (the slice's own, the sphere's tangent point)")
    pose.add_argument('--params', nargs='+', metavar='LAMBDA',
                      help="parameters of the config's constraint (alpha1 alpha2 on the sphere)")
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(run=run)


def _pose(args: argparse.Namespace, cfg: PlannerConfig) -> tuple[np.ndarray, np.ndarray]:
    """(p, R) of whichever of --pose, --tt, --params was given (the pose-token forms)."""
    form, values = next((f, v) for f, v in (('pose', args.pose), ('tt', args.tt),
                                            ('params', args.params)) if v is not None)
    waypoint = parse_waypoint([form, *values], cfg.queries)
    return waypoint_pose(cfg.constraint, waypoint)


def _as_json(feas: WrenchFeasibility) -> dict:
    groups = {g: margin_group(feas.margins, g) for g in MARGIN_GROUPS}
    return {
        'feasible': bool(feas.feasible),
        'det_J': float(feas.det_J),
        'cables': [
            {'length': float(feas.lengths[i]), 'f0': float(feas.f0[i]), 'v': float(feas.v[i]),
             'margins': {g: float(groups[g][i]) for g in MARGIN_GROUPS}}
            for i in range(N_CABLES)
        ],
    }


def _as_text(cfg: PlannerConfig, p: np.ndarray, rot: np.ndarray, feas: WrenchFeasibility) -> str:
    tau = matrix_to_tilt_torsion(rot)
    head = (['cable', 'length [m]', 'f0 [N]', 'v [N]']
            + [f'{g} [{_UNITS[g]}]' for g in MARGIN_GROUPS])
    rows = [[str(i + 1), f'{feas.lengths[i]:.4f}', f'{feas.f0[i]:.4f}', f'{feas.v[i]:.4f}']
            + [f'{margin_group(feas.margins, g)[i]:.4f}' for g in MARGIN_GROUPS]
            for i in range(N_CABLES)]
    widths = [max(len(r[k]) for r in [head] + rows) for k in range(len(head))]
    name, value = binding_constraint(feas.margins, cfg.robot)
    lines = [
        f'{cfg.robot.name}: p = [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}] m, '
        f'(phi, theta, sigma) = ({tau[0]:.4f}, {tau[1]:.4f}, {tau[2]:.4f}) rad',
        *('  '.join(c.rjust(w) for c, w in zip(r, widths)) for r in [head] + rows),
        f"feasible: {'yes' if feas.feasible else 'no'}",
        f'binding constraint: {name} = {value:.4g}',
        f'det J: {float(feas.det_J):.6g}',
    ]
    return '\n'.join(lines)


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.config or shipped_config_path(DEFAULT_CONFIG))
    p, rot = _pose(args, cfg)
    feas = evaluate(cfg.robot, p, rot)
    if not feas.nonsingular:
        raise ModelError('the force Jacobian J is singular at this pose '
                         f'(det J = {float(feas.det_J):.3g})')
    report = cfg.collision.query(p, rot) if cfg.collision is not None else None
    if args.json:
        doc = _as_json(feas)
        if report is not None:
            doc['collision'] = collision_json(report)
        print(json.dumps(doc))
    else:
        text = _as_text(cfg, p, rot, feas)
        print(text if report is None else '\n'.join([text, *collision_lines(report)]))
    free = report is None or bool(report.collision_free)
    return ExitCode.SUCCESS if feas.feasible and free else ExitCode.FAILURE
