"""Open -> graph -> solve -> displaced motion -> export never builds a frames x
individuals table: with the dense accessors (Motion.positions, Motion.present,
MotionGraph.vid) made to fail, a real scene opens in a session, takes a pin
and a drag, and its result is written as CSV and PedPy text, and its
space-time meshes (what the view draws) as VTK -- the same bytes as with them."""
import numpy as np
import pytest

from solver.graph import MotionGraph
from solver.io import read_motion, write_motion
from solver.motion import Motion
from stviz.app.session import Session

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "scenes" / "data"


def edit_and_export(out, name):
    ses = Session.open(DATA / name, window="0:300")
    g = ses.graph
    ses.set_constraints([("pin", int(v), None) for v in g.plane(0)])
    n = int(np.argmax(np.diff(g.agent_ptr)))
    v = int(g.vertices_of(n)[-1])
    ses.end_drag({v: g.pos[v] + 1.5 + 0.5j})
    m = ses.motion()
    paths = [write_motion(m, out / "edited.csv"), write_motion(m, out / "edited.txt")]
    from stviz.spacetime import DrawOptions
    from stviz.vtk_export import spacetime_meshes
    meshes = spacetime_meshes(g, ses.positions, ses.original_positions(), ses.obstacles,
                              DrawOptions(axes=False, legend=False))      # what the view draws
    drawn = [(k, np.asarray(v.points).tobytes()) for k, v in meshes.items()]
    return ses, m, [p.read_bytes() for p in paths] + drawn


@pytest.mark.parametrize("name", ["students003.txt", "crowds_zara01.txt"])
def test_the_edit_path_needs_no_dense_table(tmp_path, monkeypatch, name):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    ref_ses, ref, ref_files = edit_and_export(tmp_path / "a", name)

    def refuse(self):
        raise AssertionError("a dense frames x individuals table was built")

    monkeypatch.setattr(Motion, "positions", property(refuse))
    monkeypatch.setattr(Motion, "present", property(refuse))
    monkeypatch.setattr(MotionGraph, "vid", property(refuse))
    ses, m, files = edit_and_export(tmp_path / "b", name)
    assert files == ref_files                                    # the same bytes written
    assert m.xy.tobytes() == ref.xy.tobytes()
    moved = np.abs(ses.positions - ses.graph.pos).max()
    assert moved > 0.5                                           # the drag did move someone
    monkeypatch.undo()
    back = read_motion(tmp_path / "b" / "edited.csv", fps=m.fps)
    assert back.xy.tobytes() == m.xy.tobytes()                   # and reads back bit-equal
