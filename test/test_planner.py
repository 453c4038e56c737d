"""The planner on the paper's robots: Sec. V queries, proofs of non-existence, statuses."""

from __future__ import annotations

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.constraints import FreeConstraint, SphereConstraint
from cable_hexapod_planner.model.feasibility import evaluate, margin_widths
from cable_hexapod_planner.model.orientation import (matrix_to_quaternion, so3_distance,
                                                     tilt_torsion_to_matrix)
from cable_hexapod_planner.model.pose_parameters import ConstraintParams, Pose, TiltTorsion
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.status import PlanStatus
from cable_hexapod_planner.planning.verification import verify_path
import numpy as np
import pytest
import scipy.ndimage as ndi

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
#: two feasible (alpha1, alpha2) of Robot 2 in different connected components of the sphere map
ISLAND_A = np.array([1.571, -0.541])
ISLAND_B = np.array([-0.524, -0.541])
#: a feasible (phi, theta) of Robot 1's slice in another component than q_g
SLICE_ISLAND = np.array([2.33, 2.323])
#: (phi, theta) pairs of Robot 1's slice 0.05-0.08 rad apart on either side of a thin strip
#: where some margin is below the floor: the first end's component is small (~450 charts),
#: the second pair starts in the large one (~900 charts); the third lies elsewhere on the map
STRIP_PAIRS = [(np.array([-1.8806, 1.455]), np.array([-1.9373, 1.4113]), 'astar'),
               (np.array([-1.9373, 1.4288]), np.array([-1.8893, 1.4725]), 'gbf'),
               (np.array([1.5664, 1.7565]), np.array([1.5053, 1.7827]), 'astar')]
#: (phi, theta) of two chart centres of a cover of q_g's component of Robot 1's slice: no chart
#: that A* builds over the goal has a leg to it above the floor (once "no path" after 868 charts)
BEND_PAIR = (np.array([-1.2762851620564275, 0.8403362311716934]),
             np.array([1.8146097708657072, 1.2356350846410518]))


def planner(config, constraint=None, **settings) -> Planner:
    merged = {**config.planner, **settings}
    return Planner(config.robot, constraint or config.constraint,
                   PlannerSettings.from_mapping(merged))


def assert_verified(result, p: Planner, start, goal) -> None:
    """Independent checks of a found path: limits, continuity, end points, cable lengths."""
    assert result.status is PlanStatus.FOUND, result.message
    path = result.path
    s = p.settings
    check = verify_path(p.robot, path.positions, path.rotations, s.max_rotation_step,
                        s.max_translation_step)
    assert check.ok, check.reason
    ev = evaluate(p.robot, path.positions, path.rotations)
    assert np.all(ev.margins > 0.0)
    assert np.unique(np.sign(ev.det_J)).size == 1
    assert np.allclose(path.cable_lengths, ev.lengths)
    assert (np.allclose(path.tension_min, ev.f0 - ev.v)
            and np.allclose(path.tension_max, ev.f0 + ev.v))
    assert (np.all(path.tension_min > p.robot.tension_min)
            and np.all(path.tension_max < p.robot.tension_max))
    for lam, end in ((start, path.positions[0]), (goal, path.positions[-1])):
        assert np.allclose(p.constraint.pose(lam)[0], end, atol=1e-9)
    r_start = tilt_torsion_to_matrix(p.constraint.pose(start)[1])
    r_goal = tilt_torsion_to_matrix(p.constraint.pose(goal)[1])
    assert so3_distance(r_start, path.rotations[0]) < 1e-9
    assert so3_distance(r_goal, path.rotations[-1]) < 1e-9
    assert np.allclose(np.linalg.norm(path.quaternions, axis=1), 1.0)


@pytest.fixture(scope='module')
def robot1_astar():
    p = planner(ROBOT1, strategy='astar')
    return p, p.plan(ConstraintParams(ROBOT1.queries['q_s']),
                     ConstraintParams(ROBOT1.queries['q_g']))


def test_sec_va_straight_interpolation_is_infeasible():
    lam_s, lam_g = ROBOT1.queries['q_s'], ROBOT1.queries['q_g']
    t = np.linspace(0.0, 1.0, 400)[:, None]
    p, tau = ROBOT1.constraint.pose(lam_s + t * (lam_g - lam_s))
    assert not evaluate(ROBOT1.robot, p, tilt_torsion_to_matrix(tau)).feasible.all()


def test_sec_va_astar_path_is_feasible_and_not_shorter_than_the_geodesic(robot1_astar):
    p, result = robot1_astar
    assert_verified(result, p, ROBOT1.queries['q_s'], ROBOT1.queries['q_g'])
    geodesic = so3_distance(*(tilt_torsion_to_matrix(ROBOT1.constraint.pose(ROBOT1.queries[q])[1])
                              for q in ('q_s', 'q_g')))
    assert geodesic == pytest.approx(2.93, abs=0.005)
    assert result.cost >= geodesic
    rotation_length = so3_distance(result.path.rotations[:-1], result.path.rotations[1:]).sum()
    assert rotation_length >= geodesic
    assert result.cost < 1.5 * geodesic


def test_kept_atlas_answers_a_second_query_without_new_charts(robot1_astar):
    p, first = robot1_astar
    charts = len(p.atlas)
    again = p.plan(ConstraintParams(ROBOT1.queries['q_s']),
                   ConstraintParams(ROBOT1.queries['q_g']))
    assert again.status is PlanStatus.FOUND and again.stats['kept_atlas']
    assert again.stats['charts_created'] == 0 and len(p.atlas) == charts
    # another pair of poses inside the atlas: two chart centres on the first path
    inner = [p.manifold.params(p.atlas.charts[i].center) for i in (3, 9)]
    third = p.plan(*(ConstraintParams(x) for x in inner))
    assert third.status is PlanStatus.FOUND and third.stats['charts_created'] == 0
    assert_verified(third, p, *inner)


def _component_labels(config, n1: int = 240, n2: int = 120, floor: float = 0.0):
    """
    Label the connected components of the feasible grid of a 2-parameter constraint.

    alpha1 is periodic.  With ``floor``, the grid holds the poses whose every margin is at
    least that fraction of its interval.
    """
    con = config.constraint
    a = np.linspace(-np.pi, np.pi, n1, endpoint=False)
    b = np.linspace(con.param_lower[1], con.param_upper[1], n2)
    lam = np.stack(np.meshgrid(a, b, indexing='ij'), -1)
    p, tau = con.pose(lam)
    ev = evaluate(config.robot, p, tilt_torsion_to_matrix(tau))
    feasible = ev.feasible & np.all(ev.margins / margin_widths(config.robot) >= floor, axis=-1)
    labels, _ = ndi.label(feasible)
    for j in range(n2):  # glue the periodic seam
        left, right = labels[0, j], labels[-1, j]
        if left and right and left != right:
            labels[labels == right] = left

    def label_of(lam_q):
        i = int(np.argmin(np.abs((a - lam_q[0] + np.pi) % (2 * np.pi) - np.pi)))
        return labels[i, int(np.argmin(np.abs(b - lam_q[1])))]
    return label_of


def test_no_path_between_components_after_exhausting_the_start_component():
    label_of = _component_labels(ROBOT2)
    assert label_of(ISLAND_A) and label_of(ISLAND_B) and label_of(ISLAND_A) != label_of(ISLAND_B)
    p = planner(ROBOT2, strategy='bfs')
    result = p.plan(ConstraintParams(ISLAND_A), ConstraintParams(ISLAND_B))
    assert result.status is PlanStatus.NO_PATH
    assert 'exhausted' in result.message
    assert all(c.expanded for c in p.atlas.charts)
    # A* on the same pair also proves it (the component is finite)
    assert planner(ROBOT2, strategy='astar').plan(
        ConstraintParams(ISLAND_A), ConstraintParams(ISLAND_B)).status is PlanStatus.NO_PATH


def test_no_path_between_components_of_the_slice():
    """
    Sec. V-A's slice: no path from a small green island to q_g (Fig. 7).

    A pose of the island and q_g are both feasible, in different components of the slice map;
    breadth-first exhausts the island and says so.
    """
    label_of = _component_labels(ROBOT1)
    goal = ROBOT1.queries['q_g']
    assert label_of(SLICE_ISLAND) and label_of(goal) and label_of(SLICE_ISLAND) != label_of(goal)
    p = planner(ROBOT1, strategy='bfs')
    result = p.plan(ConstraintParams(SLICE_ISLAND), ConstraintParams(goal))
    assert result.status is PlanStatus.NO_PATH and 'exhausted' in result.message
    assert result.stats['charts_created'] == len(p.atlas) > 10


@pytest.fixture(scope='module')
def slice_labels_at_the_floor():
    return _component_labels(ROBOT1, 720, 360, floor=PlannerSettings().margin_floor)


@pytest.mark.parametrize('start, goal, strategy', STRIP_PAIRS)
def test_no_path_across_a_thin_infeasible_strip(slice_labels_at_the_floor, start, goal, strategy):
    """
    Prove no path between two poses a few hundredths of a radian apart across a thin strip.

    Start and goal lie in different components of an independent dense grid of C at the margin
    floor: the chart at the start covers the goal, but the segment to it crosses the strip, so
    the search goes on and proves no path (it never hands over a chart sequence that cannot be
    drawn on M).
    """
    label_of = slice_labels_at_the_floor
    assert label_of(start) and label_of(goal) and label_of(start) != label_of(goal)
    assert 0.05 <= np.linalg.norm(start - goal) <= 0.08
    p = planner(ROBOT1, strategy=strategy)
    result = p.plan(ConstraintParams(start), ConstraintParams(goal))
    assert result.status is PlanStatus.NO_PATH and 'exhausted' in result.message, result.message
    # the same atlas then answers a query inside the start's component
    inner = p.manifold.params(p.atlas.charts[len(p.atlas) // 2].center)
    assert_verified(p.plan(ConstraintParams(start), ConstraintParams(inner)), p, start, inner)


@pytest.mark.parametrize('strategy', ['astar', 'gbf', 'bfs'])
def test_a_goal_no_covering_chart_connects_to_is_reached_by_every_strategy(
        slice_labels_at_the_floor, strategy):
    """
    A goal of the start's component (an independent grid at the floor) has a path, always.

    The charts over it may all lack a usable leg to it: the search then adds a chart at the goal
    itself and searches its edges, instead of exhausting the component and calling it no path.
    """
    start, goal = BEND_PAIR
    assert slice_labels_at_the_floor(start) == slice_labels_at_the_floor(goal) != 0
    p = planner(ROBOT1, strategy=strategy)
    assert_verified(p.plan(ConstraintParams(start), ConstraintParams(goal)), p, start, goal)


def test_found_paths_keep_the_margin_floor_along_the_whole_path(robot1_astar):
    """
    Hold the clearance a user sets at every sample of the returned path.

    Edges included, not only at chart centres.
    """
    p, result = robot1_astar
    floor = p.settings.margin_floor
    relative = result.path.margins / margin_widths(p.robot)
    assert relative.min() >= floor
    gbf = planner(ROBOT1, strategy='gbf').plan(ConstraintParams(ROBOT1.queries['q_s']),
                                               ConstraintParams(ROBOT1.queries['q_g']))
    assert (gbf.path.margins / margin_widths(ROBOT1.robot)).min() >= floor
    for chart in p.atlas.charts[:200]:
        for j in chart.neighbours:
            assert p.manifold.connects(chart.center, p.atlas.charts[j].center)
    # and verification holds a path to it
    path = result.path
    s = p.settings
    check = verify_path(p.robot, path.positions, path.rotations, s.max_rotation_step,
                        s.max_translation_step, margin_floor=1.01 * relative.min())
    assert not check.ok and 'margin floor' in check.reason


@pytest.mark.parametrize('start', [np.array([0.5, 0.02]), np.array([-1.0, 0.05]),
                                   ROBOT1.queries['q_s_prime']])
def test_smoothing_never_raises_the_cost_and_the_cost_is_the_integral(start):
    """
    Take a shortcut only if the rotation along it is shorter; report the path's SO(3) length.

    Near the theta = 0 pole a straight segment in (phi, theta) turns the platform far more than
    the distance between its ends.
    """
    goal = ConstraintParams(ROBOT1.queries['q_g'])
    rough = planner(ROBOT1, strategy='astar', smoothing=False).plan(ConstraintParams(start), goal)
    p = planner(ROBOT1, strategy='astar')
    smooth = p.plan(ConstraintParams(start), goal)
    assert_verified(smooth, p, start, goal.values)
    assert smooth.cost <= rough.cost + 1e-9
    for result in (rough, smooth):
        rotation = so3_distance(result.path.rotations[:-1], result.path.rotations[1:]).sum()
        assert result.cost == pytest.approx(rotation, rel=1e-9)


@pytest.mark.parametrize('constraint, start, goal, strategy', [
    (None, ROBOT2.queries['q1'], ROBOT2.queries['q2'], 'astar'),
    (None, ROBOT2.queries['q2'], ROBOT2.queries['q3'], 'gbf'),
    (SphereConstraint(ROBOT2.constraint.center, ROBOT2.constraint.radius, free_torsion=True),
     np.r_[ROBOT2.queries['q2'], 0.0], np.r_[ROBOT2.queries['q3'], 0.0], 'gbf'),
    (FreeConstraint(), np.concatenate(ROBOT2.constraint.pose(ROBOT2.queries['q2'])),
     np.concatenate(ROBOT2.constraint.pose(ROBOT2.queries['q3'])), 'gbf'),
])
def test_found_paths_pass_independent_verification(constraint, start, goal, strategy):
    p = planner(ROBOT2, constraint, strategy=strategy)
    result = p.plan(ConstraintParams(start), ConstraintParams(goal))
    assert_verified(result, p, start, goal)
    assert result.stats['charts_created'] > 0 and result.stats['newton_iterations'] > 0


def test_robot2_q2_q3_straight_line_is_infeasible_but_planned_path_is_not():
    lam2, lam3 = ROBOT2.queries['q2'], ROBOT2.queries['q3']
    t = np.linspace(0.0, 1.0, 300)[:, None]
    p, tau = ROBOT2.constraint.pose(lam2 + t * (lam3 - lam2))
    assert not evaluate(ROBOT2.robot, p, tilt_torsion_to_matrix(tau)).feasible.all()
    pl = planner(ROBOT2, strategy='astar')
    assert_verified(pl.plan(ConstraintParams(lam2), ConstraintParams(lam3)), pl, lam2, lam3)


def test_smoothing_keeps_verification_and_clearance_and_lowers_cost():
    args = (ROBOT2.queries['q2'], ROBOT2.queries['q3'])
    rough_p = planner(ROBOT2, strategy='astar', smoothing=False)
    rough = rough_p.plan(*(ConstraintParams(x) for x in args))
    smooth_p = planner(ROBOT2, strategy='astar', smoothing=True)
    smooth = smooth_p.plan(*(ConstraintParams(x) for x in args))
    assert_verified(rough, rough_p, *args)
    assert_verified(smooth, smooth_p, *args)
    assert not rough.stats['smoothed'] and smooth.stats['smoothed']
    assert smooth.cost <= rough.cost + 1e-9
    frac = lambda r: np.min(r.path.margins / smooth_p.manifold.ranges)  # noqa: E731
    assert frac(smooth) >= frac(rough) * (1 - 1e-6)


def test_goal_tolerance_ends_at_a_chart_near_the_goal():
    p = planner(ROBOT2, strategy='gbf')
    result = p.plan(ConstraintParams(ROBOT2.queries['q2']), ConstraintParams(ROBOT2.queries['q3']),
                    goal_tolerance=0.02)
    assert result.status is PlanStatus.FOUND
    end = p.manifold.lift(result.path.params[-1])
    goal = p.manifold.lift(ROBOT2.queries['q3'])
    assert p.cost_function(p.settings.strategy)(end, goal) <= 0.02 + 1e-12


def _status(p, start, goal, **kwargs):
    return p.plan(ConstraintParams(np.asarray(start, float)),
                  ConstraintParams(np.asarray(goal, float)), **kwargs)


def test_typed_failures():
    p = planner(ROBOT2)
    q1, q2 = ROBOT2.queries['q1'], ROBOT2.queries['q2']
    infeasible = np.array([0.0, 0.0])
    pos, tau = ROBOT2.constraint.pose(infeasible)
    assert not evaluate(ROBOT2.robot, pos, tilt_torsion_to_matrix(tau)).feasible
    cases = {
        PlanStatus.INVALID_REQUEST: [([np.nan, 1.0], q2), (q1, [1.0]), (q1, q1)],
        PlanStatus.START_INFEASIBLE: [(infeasible, q2)],
        PlanStatus.GOAL_INFEASIBLE: [(q1, infeasible)],
    }
    for status, pairs in cases.items():
        for start, goal in pairs:
            result = _status(p, start, goal)
            assert result.status is status, (start, goal, result.message)
            assert result.path is None and result.message
    assert _status(p, q1, q2, cancelled=lambda: True).status is PlanStatus.CANCELLED
    assert _status(p, q1, q2, timeout=1e-9).status is PlanStatus.TIMEOUT
    tight = planner(ROBOT2, max_charts=3)
    assert (_status(tight, ROBOT2.queries['q2'], ROBOT2.queries['q3']).status
            is PlanStatus.BUDGET_EXCEEDED)
    assert _status(p, q1, q2, strategy='dijkstra').status is PlanStatus.INVALID_REQUEST


def test_poses_map_off_constraint_and_bad_quaternions():
    p = planner(ROBOT2)
    pos, tau = ROBOT2.constraint.pose(ROBOT2.queries['q2'])
    quat = matrix_to_quaternion(tilt_torsion_to_matrix(tau))
    goal_p, goal_tau = ROBOT2.constraint.pose(ROBOT2.queries['q1'])
    goal = Pose(goal_p, matrix_to_quaternion(tilt_torsion_to_matrix(goal_tau)))
    ok = p.plan(Pose(pos, quat), goal)
    assert ok.status is PlanStatus.FOUND
    off = p.plan(Pose(pos + np.array([0.0, 0.0, 0.01]), quat), goal)
    assert off.status is PlanStatus.START_OFF_CONSTRAINT
    off_goal = p.plan(Pose(pos, quat),
                      Pose(goal_p, matrix_to_quaternion(tilt_torsion_to_matrix(tau + 0.1))))
    assert off_goal.status is PlanStatus.GOAL_OFF_CONSTRAINT
    assert p.plan(Pose(pos, 1.01 * quat), goal).status is PlanStatus.INVALID_REQUEST
    assert (p.plan(Pose(pos, np.array([np.nan, 0, 0, 1.0])), goal).status
            is PlanStatus.INVALID_REQUEST)
    # angles and parameters take the same doorway
    assert (p.plan(TiltTorsion(tau), ConstraintParams(ROBOT2.queries['q1'])).status
            is PlanStatus.FOUND)
    bad = p.plan(ConstraintParams(ROBOT2.queries['q1'][:1]), goal)
    assert bad.status is PlanStatus.INVALID_REQUEST and 'start' in bad.message


def test_forbidden_transitions_block_the_search():
    p = Planner(ROBOT2.robot, ROBOT2.constraint, PlannerSettings(strategy='astar'),
                transition_allowed=lambda a, b: False)
    result = p.plan(ConstraintParams(ROBOT2.queries['q1']), ConstraintParams(ROBOT2.queries['q2']))
    assert result.status is PlanStatus.NO_PATH


def test_verification_rejects_what_the_limits_forbid():
    lam2, lam3 = ROBOT2.queries['q2'], ROBOT2.queries['q3']
    t = np.linspace(0.0, 1.0, 2000)[:, None]
    pos, tau = ROBOT2.constraint.pose(lam2 + t * (lam3 - lam2))
    bad = verify_path(ROBOT2.robot, pos, tilt_torsion_to_matrix(tau), 0.01, 0.001)
    assert not bad.ok and 'not wrench-feasible' in bad.reason
    pos, tau = ROBOT2.constraint.pose(np.array([ROBOT2.queries['q1'], ROBOT2.queries['q2']]))
    coarse = verify_path(ROBOT2.robot, pos, tilt_torsion_to_matrix(tau), 0.01, 0.001)
    assert not coarse.ok and 'step' in coarse.reason


def test_settings_are_validated():
    with pytest.raises(ValueError, match='unknown planner setting'):
        PlannerSettings.from_mapping({'chart_radius': 0.1, 'radius': 0.2})
    with pytest.raises(ValueError, match="planner.strategy must be one of 'astar', 'gbf', 'bfs'"):
        PlannerSettings(strategy='rrt')
    for field, value in (('chart_radius', -1.0), ('margin_floor', 0.0), ('timeout', np.nan),
                         ('max_rotation_step', 1.0)):
        with pytest.raises(ValueError, match=field):
            PlannerSettings(**{field: value})


def test_atlas_edges_never_hop_over_infeasible_slivers():
    """
    Random queries in one kept atlas of Robot 1's slice.

    Every edge of the atlas is a segment of C (no hop across a thin infeasible sliver), so no
    found chart path fails verification and pairs in different components end with "no path".
    """
    rng = np.random.default_rng(5)
    con = ROBOT1.constraint
    lam = np.column_stack([rng.uniform(-np.pi, np.pi, 3000), rng.uniform(0.0, np.pi, 3000)])
    pos, tau = con.pose(lam)
    points = lam[evaluate(ROBOT1.robot, pos, tilt_torsion_to_matrix(tau)).feasible]
    p = planner(ROBOT1, strategy='gbf')
    statuses = set()
    for _ in range(12):
        a, b = points[rng.integers(len(points), size=2)]
        result = p.plan(ConstraintParams(a), ConstraintParams(b))
        statuses.add(result.status)
        assert result.status in (PlanStatus.FOUND, PlanStatus.NO_PATH, PlanStatus.START_INFEASIBLE,
                                 PlanStatus.GOAL_INFEASIBLE), result.message
        if result.success:
            assert_verified(result, p, a, b)
    assert PlanStatus.FOUND in statuses
    m = p.manifold
    for chart in p.atlas.charts[:300]:
        for j in chart.neighbours:
            assert m.connects(chart.center, p.atlas.charts[j].center)


def test_cancel_inside_a_chart_drops_the_atlas_and_the_planner_keeps_working():
    """
    A 6-D A* plan cancelled while a chart is being clipped in.

    The stop flag is checked between neighbours: status cancelled, the half-clipped atlas is
    dropped, the next plan works.
    """
    free = FreeConstraint()
    start = np.concatenate(ROBOT2.constraint.pose(ROBOT2.queries['q2']))
    goal = np.concatenate(ROBOT2.constraint.pose(ROBOT2.queries['q3']))
    p = planner(ROBOT2, free, strategy='astar')
    calls = {'n': 0}

    def cancelled() -> bool:
        calls['n'] += 1
        return calls['n'] > 400
    result = p.plan(ConstraintParams(start), ConstraintParams(goal), cancelled=cancelled)
    assert result.status is PlanStatus.CANCELLED
    assert p.atlas.consistent
    # the flag was seen inside a chart (atlas dropped) or between two (atlas kept)
    assert ('dropped' in result.message) == (len(p.atlas) == 0)
    again = p.plan(ConstraintParams(start), ConstraintParams(goal), strategy='gbf')
    assert_verified(again, p, start, goal)
