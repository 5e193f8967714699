"""solver/edit/elimination.py, _Responses: a drag move's step 1 (a preview
solve) by superposition of kept responses equals the full solve, and is used
only where it is exact; a kept (non-preview) solve is always the full one.

Each move's answer is compared with a fresh prepare of the same constraints
(no kept anchor), and the step-1 back-substitutions are counted: a move of one
dragged vertex after the first needs none; a piece held by springs (its
translation tau moves with the target), more than RESPONSE_MAX_MOVED moved
targets, or a new Eq. 4 right-hand side solve in full."""
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from edit_common import constrained, three_pieces  # noqa: E402
from solver.edit import Constraints, Problem, elimination  # noqa: E402
from solver.edit import constraints as C  # noqa: E402


def _counting(prep):
    fac = prep.steps[1].fac
    seen = {"n": 0}
    solve = fac.solve

    def counted(*a, **k):
        seen["n"] += 1
        return solve(*a, **k)
    fac.solve = counted
    return seen


def _move(prep, c):
    """A drag move's targets (the editor marks them so: Targets.move)."""
    t = prep.targets(c)
    t.move = True
    return t


def _fresh(p, c):
    prep = elimination.prepare(p, c)
    return prep.solve(prep.targets(c)).d


def _scale(g):
    return float(np.ptp(g.pos.real) + np.ptp(g.pos.imag))


def test_a_drag_of_one_vertex_is_answered_by_its_response_and_equals_the_full_solve():
    g = three_pieces()
    p = Problem(g)
    c = constrained(g)
    prep = elimination.prepare(p, c)
    seen = _counting(prep)
    v = g.vertex(1, g.T - 1)
    worst, counts = 0.0, []
    for k in range(12):
        c = c.with_point(v, "drag", g.pos[v] + (1.5 + 0.5j) + 0.2 * k * (1 - 0.5j))
        d = prep.solve(_move(prep, c)).d
        worst = max(worst, float(np.max(np.abs(d - _fresh(p, c)))))
        counts.append(seen["n"])
        assert abs(d[v] - (c.points[v][1] - g.pos[v])) < 1e-12 * _scale(g)   # the target, met
    assert worst < 1e-10 * _scale(g), worst
    # the first move solves in full and makes the dragged vertex's response;
    # every later move of that vertex makes no step-1 back-substitution
    assert counts[-1] == counts[1] and counts[1] >= 1
    # a solve that is kept (release, undo, replay: not a preview) is the full one,
    # the same bits as a fresh prepare's whatever moves came before
    kept = prep.solve(prep.targets(c)).d
    assert seen["n"] == counts[-1] + 1
    assert np.array_equal(kept, _fresh(p, c))


def test_the_line_rows_new_value_reuses_the_anchor_and_stays_exact():
    g = three_pieces()
    p = Problem(g)
    base = constrained(g)
    points = Constraints(base.points, (), None)
    z = g.pos[g.vertex(2, 4)]
    first = C.line(g, 2, 4, (z.real, z.imag + 0.3), (1.0, 0.2))
    # the same rows, their right-hand side moved (the key is label and coefficients)
    line = lambda k: dataclasses.replace(first, rhs=first.rhs + 0.05 * k)
    c = points.with_general(line(0))
    prep = elimination.prepare(p, c)
    prep.solve(_move(prep, c))
    seen = _counting(prep)
    for k in range(1, 4):             # the same line through another point: only its h changes
        c = points.with_general(line(k))
        assert c.key == prep.key
        d = prep.solve(_move(prep, c)).d
        assert np.max(np.abs(d - _fresh(p, c))) < 1e-10 * _scale(g)
    assert seen["n"] == 0


def test_a_piece_held_by_springs_is_solved_in_full_at_every_move_and_stays_exact():
    g = three_pieces()
    p = Problem(g)
    # agent 6's piece: one point and a line, so it is solved and held by springs
    # (solver.edit.problem.spring_scale) at the translation of that point
    z = g.pos[g.vertex(7, 4)]
    c = constrained(g).with_general(C.line(g, 7, 4, (z.real, z.imag + 0.2), (1.0, -0.3)))
    v = g.vertex(6, 2)
    c = c.with_point(v, "drag", g.pos[v] + 0.4)
    prep = elimination.prepare(p, c)
    assert prep.spring[g.component == g.component[v]].any()
    seen = _counting(prep)
    for k in range(5):
        c = c.with_point(v, "drag", g.pos[v] + (0.5 - 1j) + 0.3 * k)
        d = prep.solve(_move(prep, c)).d
        assert np.max(np.abs(d - _fresh(p, c))) < 1e-10 * _scale(g)
    assert seen["n"] == 5             # tau moved with the target each time: no superposition


def test_more_moved_targets_than_the_limit_are_solved_in_full(monkeypatch):
    monkeypatch.setattr(elimination, "RESPONSE_MAX_MOVED", 2)
    g = three_pieces()
    p = Problem(g)
    pins = [g.vertex(a, t) for a in (0, 1, 2) for t in (0, 3, 6, g.T - 1)]
    c = Constraints()
    for u in pins:
        c = c.with_point(u, "pin", g.pos[u])
    prep = elimination.prepare(p, c)
    prep.solve(_move(prep, c))
    seen = _counting(prep)
    for k in range(1, 4):             # three pins moved together: more than 2
        for u in pins[1:4]:
            c = c.with_point(u, "pin", g.pos[u] + 0.1 * k)
        d = prep.solve(_move(prep, c)).d
        assert np.max(np.abs(d - _fresh(p, c))) < 1e-10 * _scale(g)
    assert seen["n"] == 3


def test_the_editors_drag_moves_use_the_responses_and_its_kept_solve_does_not():
    from solver.editor import Editor
    g = three_pieces()
    ed = Editor(g)
    for a in range(9):                          # 45 pins, more than the direct strategy's
        for t in range(0, g.T, 2):              # 24 points: the elimination strategy
            ed.pin(a, t)
    a, s = 4, 3
    z = g.pos[g.vertex(a, s)]
    ed.drag(a, s, (z.real + 0.5, z.imag))
    ed.solve()
    prep = ed._prepared
    assert prep.mode == "eliminate"
    seen = _counting(prep)
    for k in range(1, 6):
        ed.drag(a, s, (z.real + 0.5 + 0.1 * k, z.imag - 0.05 * k))
        ed.solve(preview=True)
        assert ed.stats["state"] == "exact"
    moves = seen["n"]
    shown = ed.positions.copy()
    ed.solve()                                  # the release: the full solve, kept
    assert seen["n"] == moves + 1 and moves <= 2
    assert np.max(np.abs(ed.positions - shown)) < 1e-9
