"""Mesh obstacles through coal: distances against brute force over the mesh's triangles."""

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model import collision_geometry as geo
from cable_hexapod_planner.model.collision import CollisionModel, make_obstacle
from cable_hexapod_planner.model.collision_mesh import convex_body, TriangleMesh
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.robot import ModelError
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

SEED = 77


def _random_mesh(rng, n=12):
    """Return a triangle soup in a 0.4 m cube (not closed: distances are to the triangles)."""
    verts = rng.uniform(-0.2, 0.2, (3 * n, 3))
    return verts, np.arange(3 * n).reshape(n, 3)


def _write_obj(path, verts, tris):
    lines = [f'v {x:.9f} {y:.9f} {z:.9f}' for x, y, z in verts]
    lines += [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in tris]
    path.write_text('\n'.join(lines) + '\n')
    return path


def _write_stl(path, verts, tris):
    out = ['solid test']
    for a, b, c in tris:
        n = np.cross(verts[b] - verts[a], verts[c] - verts[a])
        n = n / np.linalg.norm(n)
        out += [f'facet normal {n[0]:.6e} {n[1]:.6e} {n[2]:.6e}', 'outer loop']
        out += [f'vertex {v[0]:.9e} {v[1]:.9e} {v[2]:.9e}' for v in verts[[a, b, c]]]
        out += ['endloop', 'endfacet']
    path.write_text('\n'.join(out + ['endsolid test']) + '\n')
    return path


def _point_triangle(x, a, b, c):
    """Distance of points (n, 3) to a triangle: the projection if inside, else the edges."""
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n)
    h = (x - a) @ n
    foot = x - h[:, None] * n
    inside = np.ones(len(x), bool)
    for p, q in ((a, b), (b, c), (c, a)):
        inside &= np.cross(q - p, foot - p) @ n >= 0
    edges = [geo.point_segment(x, p, q)[0] for p, q in ((a, b), (b, c), (c, a))]
    return np.where(inside, np.abs(h), np.min(edges, axis=0))


@pytest.mark.parametrize('fmt', ['obj', 'stl'])
def test_capsule_mesh_distance_matches_brute_force_over_triangles(tmp_path, fmt):
    rng = np.random.default_rng(SEED)
    verts, tris = _random_mesh(rng)
    writer = _write_obj if fmt == 'obj' else _write_stl
    mesh = TriangleMesh(writer(tmp_path / f'm.{fmt}', verts, tris), np.ones(3))
    assert len(mesh.triangles) == len(tris)
    radius = 0.002
    s = np.linspace(0.0, 1.0, 4001)
    near = 0
    for _ in range(40):
        p0, p1 = rng.uniform(-0.35, 0.35, (2, 3))
        pts = p0 + s[:, None] * (p1 - p0)
        brute = min(_point_triangle(pts, *verts[t]).min() for t in tris)
        got = mesh.capsule_distance(p0, p1, radius) + radius
        res = np.linalg.norm(p1 - p0) / 4000 / 2
        if brute > 1e-4:  # clear: coal's distance is exact
            assert got == pytest.approx(brute, abs=res + 1e-7)
            near += brute < 0.05
        else:  # touching or crossing a triangle
            assert got <= radius + res
    assert near >= 3


def test_body_mesh_distance_equals_the_solid_box_distance(tmp_path):
    """
    A closed box mesh seen from outside: coal's distance is that to the solid box.

    The distance to the solid box is computed independently by polytope_convex.
    """
    half = np.array([0.1, 0.06, 0.03])
    box = geo.Prism.box(half)
    faces = [(0, 1, 5), (0, 5, 4), (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4),
             (3, 4, 7), (4, 5, 6), (4, 6, 7), (0, 3, 2), (0, 2, 1)]
    mesh = TriangleMesh(_write_obj(tmp_path / 'box.obj', box.vertices, np.array(faces)),
                        np.ones(3))
    plate = geo.Prism(np.array([[0.0, -0.08915], [0.07721, 0.04457], [-0.07721, 0.04457]]),
                      0.0, 0.005)
    body = convex_body(plate.vertices)
    rng = np.random.default_rng(SEED + 1)
    checked = 0
    for k in range(60):
        rot = Rotation.random(random_state=SEED + k).as_matrix()
        pos = rng.normal(size=3) * 0.15
        exact = geo.polytope_convex(pos + plate.vertices @ rot.T, plate, ('box', box))
        if exact > 1e-3:
            assert mesh.body_distance(body, rot, pos) == pytest.approx(float(exact), abs=1e-6)
            checked += 1
    assert checked > 20


def test_mesh_obstacle_in_the_model(tmp_path):
    config = load_config(shipped_config_path('robot2_sphere.yaml'))
    # a 4 cm beam mesh along x, crossing the region the cables sweep
    lo, hi = np.array([-0.3, 0.08, 0.05]), np.array([0.3, 0.12, 0.09])
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    faces = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                      (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])
    path = _write_obj(tmp_path / 'beam.obj', corners, faces)
    mesh = make_obstacle('beam', 'mesh', pose=[0, 0, 0, 0, 0, 0, 1], file=str(path))
    solid = make_obstacle('beam', 'box', pose=list(0.5 * (lo + hi)) + [0, 0, 0, 1],
                          size=hi - lo)
    rng = np.random.default_rng(SEED + 2)
    lam = np.column_stack([rng.uniform(0, 2 * np.pi, 40), rng.uniform(0.3, 1.5, 40)])
    p, tau = config.constraint.pose(lam)
    rot = tilt_torsion_to_matrix(tau)
    mesh_model, box_model = (CollisionModel(config.robot, obstacles=[ob]) for ob in (mesh, solid))
    assert mesh_model.has_meshes and not box_model.has_meshes
    with_mesh, with_box = mesh_model.query(p, rot), box_model.query(p, rot)
    clear = with_box.kind('cable_obstacle') > 1e-4
    assert np.sum(clear) > 10 and np.sum(~clear) > 3
    np.testing.assert_allclose(with_mesh.kind('cable_obstacle')[clear],
                               with_box.kind('cable_obstacle')[clear], atol=1e-6)
    np.testing.assert_array_equal(with_mesh.collision_free, with_box.collision_free)


def test_unreadable_mesh_is_rejected(tmp_path):
    bad = tmp_path / 'frame.stl'
    bad.write_text('garbage')
    with pytest.raises(ModelError, match=r'collision.frame.file: cannot read mesh .*frame.stl'):
        make_obstacle('frame', 'mesh', pose=[0, 0, 0, 0, 0, 0, 1], file=str(bad))
