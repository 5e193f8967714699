"""solver/edit/constraints.py: an immutable constraint set keyed once, by vertex."""
import numpy as np
import pytest

from solver import MotionGraph, StvizError
from solver.edit import constraints as C
from solver.edit.constraints import Constraints, make_linear
from solver.dev.synth import marching_group


@pytest.fixture(scope="module")
def graph():
    return MotionGraph(marching_group(6, 61, seed=2))


def test_every_change_is_a_new_set_and_the_old_one_is_untouched():
    a = Constraints().with_point(3, "pin", 1 + 1j)
    b = a.with_point(4, "drag", 2j)
    c = b.without_point(3)
    assert a.vertices == (3,) and b.vertices == (3, 4) and c.vertices == (4,)
    with pytest.raises(TypeError):
        a.points[9] = ("pin", 0j)                 # read-only
    assert a.vertices == (3,)


def test_the_key_is_the_structure_and_values_are_the_targets():
    a = Constraints().with_point(3, "pin", 1 + 1j).with_point(7, "drag", 0j)
    moved = a.with_point(7, "drag", 5 + 5j)
    assert moved.key == a.key and not moved.same(a)
    assert a.with_point(7, "pin", 0j).same(a)      # a pin and a drag at one target solve alike
    assert a.without_point(3).key != a.key


def test_a_vertex_is_held_once_and_keeps_its_place_when_put_again():
    a = Constraints().with_point(9, "pin", 0j).with_point(2, "pin", 0j).with_point(9, "drag", 1j)
    assert list(a.points) == [9, 2] and a.points[9] == ("drag", 1j) and len(a) == 2
    with pytest.raises(StvizError, match="pin or drag"):
        a.with_point(1, "glue", 0j)


def test_terms_on_one_vertex_add_up_and_cancelling_ones_are_refused():
    c = make_linear("x", [4, 2, 4], [[1, 1, 2]], [3.0], {})
    assert c.vertices.tolist() == [2, 4] and c.coeffs.tolist() == [[1, 3]]
    assert not c.coeffs.flags.writeable
    with pytest.raises(StvizError, match="cancel"):
        make_linear("y", [4, 4], [[1, -1]], [0.0], {})
    with pytest.raises(StvizError, match="finite"):
        make_linear("z", [4], [[np.inf]], [0.0], {})


def test_velocity_rows_use_the_next_plane_or_the_previous_one_at_the_end(graph):
    g = graph
    v = C.velocity(g, 0, 1, (1.0, 0.0))
    assert v.vertices.tolist() == sorted([g.vertex(0, 1), g.vertex(0, 2)])
    last = C.velocity(g, 0, g.T - 1, (1.0, 0.0))
    assert last.vertices.tolist() == sorted([g.vertex(0, g.T - 2), g.vertex(0, g.T - 1)])
    z = g.pos.copy()
    z[g.vertex(0, 2)] = z[g.vertex(0, 1)] + g.dt * (1.0 + 0j)     # moving at 1 m/s along x
    assert np.allclose((v.coeffs @ z[v.vertices]).real, v.rhs)


def test_a_line_row_measures_metres_across_the_line(graph):
    g = graph
    ln = C.line(g, 0, 1, (0.0, 2.0), (3.0, 0.0))
    z = np.zeros(g.V, complex)
    z[g.vertex(0, 1)] = 5 + 2.75j                   # 0.75 m off the line y = 2
    assert abs(abs((ln.coeffs @ z[ln.vertices]).real - ln.rhs)[0] - 0.75) < 1e-12


def test_rows_given_twice_are_refused_with_or_without_a_conflict(graph):
    g = graph
    s = Constraints().with_general(C.relative(g, 0, 1, 2, (1.0, 0.0)))
    with pytest.raises(StvizError, match="given twice"):
        s.with_general(C.relative(g, 0, 1, 2, (1.0, 0.0)))
    with pytest.raises(StvizError, match=r"conflict.*off by 0\.5 m"):
        s.with_general(C.relative(g, 0, 1, 2, (1.0, 0.5)))
