"""stviz/serve/plan.py: what the page's plan playback draws (per plane the
present individuals' positions, their colours, the discs' radius, obstacles)."""
import numpy as np
import pytest

from serve_common import copy_scene
from stviz.serve import plan


class _Poly:
    name = "p"
    corners = np.array([0 + 0j, 2 + 0j, 2 + 1j])
    points = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])


class _Disc:
    name = "c"
    center, radius = complex(5, -1), 0.5


class _Other:
    name = "w"

    def bounds(self):
        return (-3.0, -4.0, -2.0, 9.0)


def test_obstacles_as_the_canvas_draws_them():
    got = plan.obstacle_shapes([_Poly(), _Disc(), _Other()])
    assert got[0] == {"polygon": [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]}
    assert got[1] == {"circle": [5.0, -1.0, 0.5]}
    assert got[2] == {"box": [-3.0, -4.0, -2.0, 9.0]}


@pytest.fixture(scope="module")
def ses(tmp_path_factory):
    from stviz.app.session import Session
    return Session.open(copy_scene(tmp_path_factory.mktemp("plan")))


def test_every_plane_with_its_present_individuals_at_their_positions(ses):
    g = ses.graph
    d = plan.plan_data(ses)
    assert len(d["planes"]) == len(d["times"]) == g.T
    assert d["times"] == pytest.approx(list(g.times), abs=1e-3)
    for s, rows in enumerate(d["planes"]):
        vs = g.plane(s)
        assert [r[2] for r in rows] == [int(n) for n in g.vagent[vs]]
        xy = np.array([r[0] + 1j * r[1] for r in rows])
        d_xy = xy - ses.positions[vs]
        assert max(np.abs(d_xy.real).max(), np.abs(d_xy.imag).max()) <= 0.005 + 1e-12   # to the cm
    assert len(d["colours"]) == g.N and all(c.startswith("#") and len(c) == 7 for c in d["colours"])
    assert d["radius"] == pytest.approx(ses.scene.threshold / 2)
    x0, y0, x1, y1 = d["box"]
    z = ses.positions
    assert x0 < z.real.min() and x1 > z.real.max() and y0 < z.imag.min() and y1 > z.imag.max()


def test_given_positions_are_drawn_and_a_large_graph_sends_every_kth_plane(ses, monkeypatch):
    g = ses.graph
    moved = ses.positions + 10.0
    d = plan.plan_data(ses, moved)
    assert d["planes"][0][0][0] == pytest.approx(round(moved[g.plane(0)[0]].real, 2))
    monkeypatch.setattr(plan, "MAX_POINTS", max(1, g.V // 3))
    d = plan.plan_data(ses)
    assert 3 <= len(d["planes"]) < g.T
    assert d["times"][-1] == pytest.approx(float(g.times[-1]), abs=1e-3)     # the last plane kept
    assert d["times"] == sorted(d["times"])
