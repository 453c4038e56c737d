"""
Cost of the collision checks per pose, beside the wrench-feasibility check's own cost.

    .venv/bin/python bench/collisions.py [--json FILE] [--repeats N] [--seconds S]

Robot 2 (config/robot2_sphere.yaml) at random poses on its sphere constraint (alpha1 in
[0, 2 pi), alpha2 in [0.3, pi/2]), with the default collision model (cable-cable, shared
anchors, cable-platform prism) and five primitive obstacles: the four of the obstacle example
(config/robot2_obstacles.yaml: two balls in the cables' way, the floor, a table) and a column
(cylinder) beside the sphere.  Mesh checks (the table as a 12-triangle mesh plus a 4-beam
frame, 48 triangles, through coal) are timed separately.  Prints microseconds per pose for
batches of 1 to 10^4 poses (best of the repeats), and the cost per sample of certifying a
planned path collision-free between its samples (check_motion on the example's q2 -> q3 path),
and writes them to JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import tempfile
import time

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model import feasibility
from cable_hexapod_planner.model.collision import CollisionModel, make_obstacle
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.collisions import check_motion
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
import numpy as np

BATCHES = (1, 10, 100, 1000, 10000)
SEED = 7


def primitive_obstacles() -> list:
    """Return the obstacle example's four primitives and a column (cylinder) beside the sphere."""
    scene = load_config(shipped_config_path('robot2_obstacles.yaml')).collision.obstacles
    return [*scene, make_obstacle('column', 'cylinder', pose=[0.15, 0.15, 0.3, 0, 0, 0, 1],
                                  radius=0.02, length=0.2)]


def _box_triangles(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return corners, np.array(faces)


def write_obj(path: Path, boxes: list[tuple[np.ndarray, np.ndarray]]) -> Path:
    """Write an OBJ file of axis-aligned boxes (12 triangles each)."""
    lines, offset = [], 0
    for lo, hi in boxes:
        verts, faces = _box_triangles(np.asarray(lo, float), np.asarray(hi, float))
        lines += [f'v {x:.6f} {y:.6f} {z:.6f}' for x, y, z in verts]
        lines += [f'f {a + 1 + offset} {b + 1 + offset} {c + 1 + offset}' for a, b, c in faces]
        offset += len(verts)
    path.write_text('\n'.join(lines) + '\n')
    return path


def mesh_obstacles(folder: Path) -> list:
    """Return the table as a mesh, and a frame of four vertical beams beside the base anchors."""
    table = write_obj(folder / 'table.obj', [((-0.25, -0.25, 0.41), (0.25, 0.25, 0.45))])
    beams = [((x - 0.02, y - 0.02, -0.05), (x + 0.02, y + 0.02, 0.45))
             for x, y in ((0.4, 0.4), (-0.4, 0.4), (0.4, -0.4), (-0.4, -0.4))]
    frame = write_obj(folder / 'frame.obj', beams)
    return [make_obstacle('table_mesh', 'mesh', pose=[0, 0, 0, 0, 0, 0, 1], file=str(table)),
            make_obstacle('frame', 'mesh', pose=[0, 0, 0, 0, 0, 0, 1], file=str(frame))]


def planned_path():
    """Return the obstacle example's q2 -> q3 path (Greedy Best-First), collision-free."""
    config = load_config(shipped_config_path('robot2_obstacles.yaml'))
    planner = Planner(config.robot, config.constraint, PlannerSettings(strategy='gbf'),
                      collision=config.collision)
    return planner.plan(ConstraintParams(config.queries['q2']),
                        ConstraintParams(config.queries['q3'])).path


def poses(config, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    lam = np.column_stack([rng.uniform(0.0, 2.0 * np.pi, count),
                           rng.uniform(0.3, 0.5 * np.pi, count)])
    p, tau = config.constraint.pose(lam)
    return p, tilt_torsion_to_matrix(tau)


class _Unpruned:
    """The worst case: every pair computed exactly, as if every obstacle were near."""

    def __init__(self, model: CollisionModel) -> None:
        self.model = model

    def query(self, p: np.ndarray, rot: np.ndarray):
        return self.model.query(p, rot, prune=False)


def per_pose_us(fn, batch: int, repeats: int, seconds: float) -> float:
    """Best over ``repeats`` of the mean time per pose of fn() [us]."""
    best = np.inf
    for _ in range(repeats):
        calls, start = 0, time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed > seconds / repeats:
                break
        best = min(best, elapsed / calls / batch * 1e6)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', type=Path, default=Path(__file__).with_suffix('.json'))
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--seconds', type=float, default=1.5, help='time budget per cell')
    args = parser.parse_args()
    config = load_config(shipped_config_path('robot2_sphere.yaml'))
    robot = config.robot
    models = {'self (cable-cable, cable-platform)': CollisionModel(robot),
              'self + 5 primitives': CollisionModel(robot, obstacles=primitive_obstacles())}
    unpruned = CollisionModel(robot, obstacles=primitive_obstacles())
    models['self + 5 primitives, every pair exact (no pruning)'] = _Unpruned(unpruned)
    with tempfile.TemporaryDirectory() as tmp:
        meshes = mesh_obstacles(Path(tmp))
        models['self + 2 meshes (coal)'] = CollisionModel(robot, obstacles=meshes)
    rng = np.random.default_rng(SEED)
    rows = []
    for batch in BATCHES:
        p, rot = poses(config, batch, rng)
        row = {'batch': batch, 'feasibility.evaluate': per_pose_us(
            lambda: feasibility.evaluate(robot, p, rot), batch, args.repeats, args.seconds)}
        for name, model in models.items():
            if 'mesh' in name and batch > 1000:
                row[name] = None
                continue
            row[name] = per_pose_us(lambda: model.query(p, rot), batch, args.repeats,
                                    args.seconds)
        free = models['self + 5 primitives'].query(p, rot).collision_free
        row['collision-free fraction (primitives)'] = float(np.mean(free))
        rows.append(row)
    path = planned_path()
    scene = models['self + 5 primitives']
    certify = {'samples': len(path.positions), 'check_motion us per sample': per_pose_us(
        lambda: check_motion(scene, path.positions, path.rotations), len(path.positions),
        args.repeats, args.seconds), 'query us per sample': per_pose_us(
        lambda: scene.query(path.positions, path.rotations), len(path.positions),
        args.repeats, args.seconds)}
    names = list(rows[0])
    width = max(len(n) for n in names)
    print('microseconds per pose (best of %d), robot2_sphere, random poses on the sphere'
          % args.repeats)
    print(f"{'':{width}}" + ''.join(f'{b:>10}' for b in BATCHES))
    for name in names[1:]:
        cells = [r[name] for r in rows]
        text = [f"{'-':>10}" if c is None else f'{c:>10.2f}' for c in cells]
        print(f'{name:{width}}' + ''.join(text))
    print(f"certifying the example's q2 -> q3 path ({certify['samples']} samples) collision-free "
          f"between its samples: {certify['check_motion us per sample']:.2f} us per sample "
          f"(the query alone: {certify['query us per sample']:.2f})")
    args.json.write_text(json.dumps({'unit': 'us per pose', 'seed': SEED, 'rows': rows,
                                     'certify_path': certify}, indent=1) + '\n')
    print(f'written {args.json}')


if __name__ == '__main__':
    main()
