"""The rows that bound each TOPP-RA stage (planning/stage_rows.py), on polygons known by hand."""
from cable_hexapod_planner.planning.stage_rows import binding_rows
import numpy as np


def _rows(*rows):
    """One stage from rows (a, b, c) of a u + b x + c <= 0."""
    a, b, c = (np.array([[r[k] for r in rows]], float) for k in range(3))
    return a, b, c


def test_a_square_keeps_its_four_sides_and_drops_what_they_imply():
    # |u| <= 1 and x <= 2 with x in [0, 3]: u - 5 <= 0, x - 10 <= 0 and u + x - 10 <= 0 are implied
    a, b, c = _rows((1, 0, -1), (-1, 0, -1), (0, 1, -2), (1, 0, -5), (0, 1, -10), (1, 1, -10))
    a2, b2, c2 = binding_rows(a, b, c, np.array([[0.0, 3.0]]))
    assert a2.shape == (1, 3)
    kept = {(a2[0, k], b2[0, k], c2[0, k]) for k in range(3)}
    assert kept == {(1.0, 0.0, -1.0), (-1.0, 0.0, -1.0), (0.0, 1.0, -2.0)}


def test_a_row_through_a_vertex_is_kept():
    # the triangle u >= 0, x >= 0 (the box), u + x <= 1; u <= 1 touches it at (1, 0) only
    a, b, c = _rows((-1, 0, 0), (1, 1, -1), (1, 0, -1), (0, 1, -7))
    a2, b2, c2 = binding_rows(np.repeat(a, 2, 0), np.repeat(b, 2, 0), np.repeat(c, 2, 0),
                              np.array([[0.0, 5.0], [0.0, 5.0]]))
    assert a2.shape == (2, 3)
    for stage in range(2):
        np.testing.assert_array_equal(np.c_[a2[stage], b2[stage], c2[stage]],
                                      [[-1.0, 0.0, 0.0], [1.0, 1.0, -1.0], [1.0, 0.0, -1.0]])


def test_an_empty_stage_keeps_every_row():
    # u >= 1 and u <= -1: no (u, x) at all; TOPP-RA must see every row to report the stage
    a, b, c = _rows((-1, 0, 1), (1, 0, 1), (0, 1, -1))
    a2, b2, c2 = binding_rows(a, b, c, np.array([[0.0, 1.0]]))
    np.testing.assert_array_equal(np.c_[a2[0], b2[0], c2[0]], np.c_[a[0], b[0], c[0]])


def test_stages_with_fewer_binding_rows_are_padded_by_rows_that_hold_everywhere():
    a = np.array([[1.0, -1.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    b = np.array([[0.0, 0.0, 1.0, 1.0], [0.0, 1.0, 0.0, 0.0]])
    c = np.array([[-1.0, -1.0, -1.5, -0.5], [-2.0, -9.0, -1.0, -1.0]])
    a2, b2, c2 = binding_rows(a, b, c, np.array([[0.0, 4.0], [0.0, 4.0]]))
    k = a2.shape[1]
    assert k == 4     # stage 0: all four bound it; stage 1: one row (u <= 2) and padding
    np.testing.assert_array_equal(np.c_[a2[1], b2[1], c2[1]][0], [1.0, 0.0, -2.0])
    np.testing.assert_array_equal(a2[1, 1:], 0.0)
    np.testing.assert_array_equal(b2[1, 1:], 0.0)
    np.testing.assert_array_equal(c2[1, 1:], -1.0)
