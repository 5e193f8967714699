"""solver/edit/diagnose.py: constraints that cannot hold together are named, with
whether they conflict (and by how much) or only repeat each other (issue 21)."""
from pathlib import Path

import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.edit.diagnose import check_independent
from solver.dev.synth import marching_group

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def graph():
    return MotionGraph(marching_group(6, 61, seed=2))


def solve_error(graph, build):
    ed = Editor(graph)
    ed.pin(5, 0)
    build(ed, graph)
    with pytest.raises(StvizError) as e:
        ed.solve()
    return str(e.value)


def here(g, a=0, s=1):
    z = g.pos[g.vertex(a, s)]
    return float(z.real), float(z.imag)


def test_two_parallel_lines_one_metre_apart_conflict(graph):
    msg = solve_error(graph, lambda ed, g: (ed.constrain_line(0, 1, (0, 0), (1, 0)),
                                            ed.constrain_line(0, 1, (0, 1), (1, 0))))
    assert "conflict" in msg and "off by 1 m" in msg
    assert "through (0, 0)" in msg and "through (0, 1)" in msg


def test_parallel_lines_of_opposite_direction_conflict(graph):
    msg = solve_error(graph, lambda ed, g: (ed.constrain_line(0, 1, (0, 0), (1, 0)),
                                            ed.constrain_line(0, 1, (3, 1.5), (-2, 0))))
    assert "conflict" in msg and "off by 1.5 m" in msg


def test_one_line_given_twice_through_different_points_is_redundant(graph):
    msg = solve_error(graph, lambda ed, g: (ed.constrain_line(0, 1, (0, 0), (1, 0)),
                                            ed.constrain_line(0, 1, (7, 0), (-1, 0))))
    assert "redundant, each repeats the others" in msg and "conflict," not in msg


def test_the_same_line_twice_is_given_twice(graph):
    ed = Editor(graph)
    ed.constrain_line(0, 1, (0, 0), (1, 0))
    with pytest.raises(StvizError, match="given twice"):
        ed.constrain_line(0, 1, (0, 0), (1, 0))


def test_a_pin_and_a_line_not_through_it_conflict_by_the_distance(graph):
    x, y = here(graph)
    msg = solve_error(graph, lambda ed, g: (ed.pin(0, 1), ed.constrain_line(0, 1, (x, y + 2.5), (1, 0))))
    assert "pin of individual 0 at plane 2" in msg and "line constraint on individual 0" in msg
    assert "off by 2.5 m" in msg


def test_a_pin_and_a_line_through_it_are_redundant(graph):
    x, y = here(graph)
    msg = solve_error(graph, lambda ed, g: (ed.pin(0, 1), ed.constrain_line(0, 1, (x + 3, y), (1, 0))))
    assert "redundant" in msg and "conflict," not in msg


def test_three_lines_without_a_common_point_conflict_and_all_are_named(graph):
    msg = solve_error(graph, lambda ed, g: (ed.constrain_line(0, 1, (0, 0), (1, 0)),
                                            ed.constrain_line(0, 1, (0, 0), (0, 1)),
                                            ed.constrain_line(0, 1, (1, 1), (1, -1))))
    assert msg.count("line constraint on individual 0") == 3 and "conflict" in msg
    assert "off by 1.41 m" in msg


def test_three_lines_through_one_point_are_redundant(graph):
    msg = solve_error(graph, lambda ed, g: (ed.constrain_line(0, 1, (2, 2), (1, 0)),
                                            ed.constrain_line(0, 1, (2, 2), (0, 1)),
                                            ed.constrain_line(0, 1, (2, 2), (1, 1))))
    assert "redundant" in msg and msg.count("line constraint on individual 0") == 3


@pytest.mark.parametrize("slope", [1e-6, 1e-3, 1e-2])
def test_nearly_parallel_lines_meeting_far_away_are_named(graph, slope):
    msg = solve_error(graph, lambda ed, g: (ed.constrain_line(0, 1, (0, 0), (1, 0)),
                                            ed.constrain_line(0, 1, (0, 1), (1, slope))))
    assert msg.count("line constraint on individual 0") == 2
    assert "conflict" in msg or "nearly dependent" in msg


def test_nearly_parallel_lines_meeting_where_the_individual_is_hold(graph):
    x, y = here(graph)
    ed = Editor(graph)
    ed.pin(5, 0)
    ed.constrain_line(0, 1, (x, y), (1, 0))
    ed.constrain_line(0, 1, (x, y), (1, 1e-2))
    ed.solve()
    assert ed.constraint_residual() < 1e-9
    assert abs(ed.positions[graph.vertex(0, 1)] - complex(x, y)) < 1e-6


def test_two_pins_on_one_vertex(graph):
    """A second pin on a vertex moves the pin (one constraint per vertex); a pin and
    a linear constraint holding the vertex elsewhere conflict by the distance."""
    g = graph
    ed = Editor(g)
    ed.pin(0, 1, at=(1.0, 2.0))
    ed.pin(0, 1, at=(3.0, 2.0))
    assert ed.fixed == {g.vertex(0, 1): 3 + 2j}
    x, y = here(g)
    msg = solve_error(g, lambda ed, g: (ed.pin(0, 1), ed.constrain_linear([(0, 1, 1.0)], complex(x + 0.75, y),
                                                                           label="held elsewhere")))
    assert "pin of individual 0 at plane 2; held elsewhere" in msg and "off by 0.75 m" in msg


def test_check_independent_accepts_independent_rows():
    cols = [(np.array([0]), np.array([1.0 + 0j])), (np.array([0]), np.array([1j])),
            (np.array([1]), np.array([1.0 + 0j]))]
    check_independent(cols, ["a", "a", "b"], 2, np.zeros(3))


def test_two_lines_on_one_individual_in_a_scene_file_both_hold_or_conflict(tmp_path):
    """The scene layer keeps both line entries (it replaced the first by the second
    without a word), so the conflict is named."""
    from solver.scene import replay
    from solver.scene.document import load_scene
    text = (ROOT / "scenes" / "fig3.toml").read_text()
    lines = ('\n[[constraints]]\nop = "line"\nagent = 4\nsample = 5\npoint = [0.0, 0.0]\n'
             'direction = [1.0, 0.0]\n\n[[constraints]]\nop = "line"\nagent = 4\nsample = 5\n'
             'point = [0.0, 1.0]\ndirection = [1.0, 0.0]\n')
    path = tmp_path / "fig3.toml"
    path.write_text(text.replace('source = "motions/', f'source = "{ROOT}/scenes/motions/') + lines)
    sc = load_scene(path)
    with pytest.raises(StvizError, match="line constraint on individual 4 at plane 6.*line constraint on "
                                         "individual 4 at plane 6.*off by 1 m"):
        replay.edit_stage(sc, replay.composed(sc, sc.compose))
