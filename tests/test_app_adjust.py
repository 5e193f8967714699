"""stviz/app/adjust.py: the session's reach and formation edges (issue 20),
headless and measured.

* the reach a gesture carries: none of its own when it is the scene's, an
  unlimited one when turned off in a scene with a default;
* reach_of says the reach at a vertex (its constraint's, else the gesture's);
* reach_note names the reachless constraints that make a reach hold nothing;
* toggle_edge refuses one vertex twice and two planes, changing nothing;
  set_prune_length refuses a length <= 0; an unchanged length is no undo step.
"""
from pathlib import Path

import numpy as np
import pytest

from solver.edit.reach import Spec
from solver.errors import StvizError
from stviz.app.session import Session

ZARA = (Path(__file__).resolve().parent.parent / "scenes" / "data" / "crowds_zara01.txt").as_posix()


def session(tmp_path, head=""):
    p = tmp_path / "z.toml"
    p.write_text(f'[scene]\nname = "z"\nsample_every = 2\n{head}\n\n'
                 f'[[clips]]\nname = "zara"\nsource = "{ZARA}"\nfps = 2.5\n')
    return Session.open(p)


def test_the_reach_a_gesture_carries(tmp_path):
    ses = session(tmp_path, head="reach = {seconds = 4, metres = 2}")
    g = ses.graph
    v, w = int(g.vertex(61, 200)), int(g.vertex(99, 300))
    assert ses.reach == Spec(4, 2) and ses.reach_of(v) == Spec(4, 2)
    ses.end_drag({v: g.pos[v] + 1j})
    assert ses.layer[ses.point_key(v)].reach is None          # the scene's: not written again
    ses.set_reach(None)
    assert ses.reach_of(w) is None and ses.reach_of(v) == Spec(4, 2)
    ses.end_drag({w: g.pos[w] + 1j})
    assert ses.layer[ses.point_key(w)].reach == Spec()         # reaches its whole piece
    assert ses.reach_of(w) == Spec()


def test_reach_note_names_the_constraints_without_a_reach(tmp_path):
    ses = session(tmp_path)
    g = ses.graph
    v, w = int(g.vertex(61, 200)), int(g.vertex(64, 200))
    ses.set_constraints([("pin", w, None)])
    ses.set_reach({"seconds": 5, "metres": 3})
    ses.end_drag({v: g.pos[v] + 1j})
    assert "1 other constraint on this piece has no reach" in ses.reach_note(v)
    ses.set_reach({"seconds": 5, "metres": 3}, vertices=[w])
    assert ses.reach_note(v) == ""
    ext = ses.reach_extent()
    assert 0 < ext["seconds"] <= 5 + 1e-9 and ext["metres"] <= 3


def test_bad_edges_and_lengths_change_nothing(tmp_path):
    ses = session(tmp_path)
    g = ses.graph
    a, b = (int(x) for x in g.plane(200)[:2])
    c = int(g.plane(201)[0])
    depth, n = ses.history.depth, len(g.formation_edges)
    with pytest.raises(StvizError, match="two different vertices"):
        ses.toggle_edge(a, a)
    with pytest.raises(StvizError, match="one plane"):
        ses.toggle_edge(a, c)
    with pytest.raises(StvizError, match="prune length"):
        ses.set_prune_length(-1)
    ses.set_prune_length(None)                                # nothing to change
    assert ses.history.depth == depth and len(ses.graph.formation_edges) == n
    assert ses.graph_options == {}
    e = g.formation_edges
    joined = lambda x, y: bool(np.any(((e[:, 0] == x) & (e[:, 1] == y)) | ((e[:, 0] == y) & (e[:, 1] == x))))
    pl = [int(x) for x in g.plane(200)]
    x, y = next((x, y) for x in pl for y in pl if x < y and not joined(x, y))
    assert ses.toggle_edge(x, y) is True
    assert len(ses.graph.formation_edges) == n + 1 and ses.history.depth == depth + 1
