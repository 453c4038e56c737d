"""
Atlases saved to and loaded from files.

A matching file answers queries with no new chart; a file built for another robot, limits,
wrench, constraint or settings is refused with the reason, and so is a corrupt one.
"""

from __future__ import annotations

import dataclasses
import io

from cable_hexapod_planner.atlas.atlas_store import AtlasFileError
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.constraints import SphereConstraint
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.model.robot import HexapodRobot, WrenchEllipsoid
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.status import PlanStatus
import numpy as np
import pytest

ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
Q1, Q2, Q3 = (ConstraintParams(ROBOT2.queries[q]) for q in ('q1', 'q2', 'q3'))


def planner(robot=None, constraint=None, **settings) -> Planner:
    merged = {**ROBOT2.planner, 'strategy': 'astar', **settings}
    return Planner(robot or ROBOT2.robot, constraint or ROBOT2.constraint,
                   PlannerSettings.from_mapping(merged))


@pytest.fixture(scope='module')
def saved(tmp_path_factory):
    p = planner()
    assert p.plan(Q2, Q3).success
    path = tmp_path_factory.mktemp('atlas') / 'atlas.npz'
    p.save_atlas(path)
    return p, path


def test_a_loaded_atlas_is_the_saved_one_and_answers_from_it(saved):
    p, path = saved
    q = planner()
    q.load_atlas(path)
    assert len(q.atlas) == len(p.atlas) > 20
    for a, b in zip(p.atlas.charts, q.atlas.charts):
        assert np.array_equal(a.center, b.center) and np.array_equal(a.basis, b.basis)
        assert a.neighbours == b.neighbours
        assert (a.border, a.expanded, a.incomplete) == (b.border, b.expanded, b.incomplete)
        assert np.array_equal(a.domain.vertices, b.domain.vertices)
        assert np.array_equal(a.domain.incidence, b.domain.incidence)
    result = q.plan(Q2, Q3)
    assert result.status is PlanStatus.FOUND and result.stats['kept_atlas']
    assert result.stats['charts_created'] == 0
    # the loaded polytopes clip and expand like the originals: the atlas keeps growing
    grown = q.plan(Q3, Q1)
    assert grown.status is PlanStatus.FOUND and grown.stats['charts_created'] > 0


def _robot(**changes) -> HexapodRobot:
    r = ROBOT2.robot
    fields = {f.name: getattr(r, f.name) for f in dataclasses.fields(r) if f.init}
    return HexapodRobot(**{**fields, **changes})


ell = ROBOT2.robot.ellipsoid
MISMATCHES = {
    'other robot geometry: robot.base_anchors': {
        'robot': _robot(base_anchors=ROBOT2.robot.base_anchors * 1.01)},
    'other limits: limits.tension_max': {'robot': _robot(tension_max=6.0)},
    'other wrench: wrench.center': {'robot': _robot(ellipsoid=WrenchEllipsoid(
        ell.center * 1.1, ell.matrix, ell.load_point))},
    'other pose constraint: radius': {'constraint': SphereConstraint(
        ROBOT2.constraint.center, 0.131)},
    'other pose constraint: free_torsion': {'constraint': SphereConstraint(
        ROBOT2.constraint.center, ROBOT2.constraint.radius, free_torsion=True)},
    'other atlas settings: planner.chart_radius': {'chart_radius': 0.2},
    'other manifold settings: planner.margin_floor': {'margin_floor': 2e-3},
    'other manifold settings: planner.slack_weight': {'slack_weight': 0.3},
}


@pytest.mark.parametrize('reason', list(MISMATCHES))
def test_a_file_built_for_something_else_is_refused_with_the_reason(saved, reason):
    _, path = saved
    q = planner(**MISMATCHES[reason])
    torsion = [0.0] * (q.constraint.dim - 2)  # sigma = 0 where the constraint frees it
    assert q.plan(ConstraintParams(np.r_[Q1.values, torsion]),
                  ConstraintParams(np.r_[Q2.values, torsion])).success
    before = q.atlas
    with pytest.raises(AtlasFileError, match=reason):
        q.load_atlas(path)
    assert q.atlas is before  # the kept atlas stays as it was


def _tampered(path, tmp_path, **changes):
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    arrays.update(changes)
    for name in [n for n, v in changes.items() if v is None]:
        del arrays[name]
    out = tmp_path / 'tampered.npz'
    np.savez_compressed(out, **arrays)
    return out


def test_corrupt_or_foreign_files_are_refused(saved, tmp_path):
    _, path = saved
    data = path.read_bytes()
    truncated = tmp_path / 'truncated.npz'
    truncated.write_bytes(data[: len(data) // 2])
    garbage = tmp_path / 'garbage.npz'
    garbage.write_bytes(bytes(range(256)) * 10)
    foreign = tmp_path / 'foreign.npz'
    np.savez(foreign, x=np.zeros(3))
    with np.load(path) as d:
        centers, edges = d['centers'], d['edges']
    cases = {
        truncated: 'not a readable atlas file',
        garbage: 'not a readable atlas file',
        tmp_path / 'missing.npz': 'not a readable atlas file',
        foreign: 'not an atlas file',
        _tampered(path, tmp_path, stamp=np.array('{')): 'unreadable stamp',
        _tampered(path, tmp_path, centers=centers[:, :-1]): 'corrupt atlas data',
        _tampered(path, tmp_path, edges=edges + len(centers)): 'corrupt atlas data',
        _tampered(path, tmp_path, vertices_counts=None): 'corrupt atlas data',
    }
    q = planner()
    for bad, reason in cases.items():
        with pytest.raises(AtlasFileError, match=reason):
            q.load_atlas(bad)
        assert len(q.atlas) == 0


def test_an_inconsistent_atlas_is_not_saved(tmp_path):
    p = planner()
    p.atlas.consistent = False
    with pytest.raises(AtlasFileError, match='inconsistent'):
        p.save_atlas(io.BytesIO())
