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


def walking_crowd(n=30, frames=40, walk=120.0, spread=4.0, outlier=None, seed=1):
    """n individuals in a `spread` m cluster walking `walk` m along x; `outlier`:
    one more standing still there (x, y)."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(0, spread, (n, 2))
    t = np.linspace(0, 1, frames)[:, None, None]
    p = start[None] + t * np.array([walk, 0.0])[None, None]
    if outlier is not None:
        p = np.concatenate([p, np.broadcast_to(np.array(outlier, float), (frames, 1, 2))], axis=1)
    return p


def test_the_focus_follows_a_walking_crowd_at_one_zoom_and_frames_everyone():
    p = walking_crowd()
    boxes = plan.focus_boxes([p[s] for s in range(len(p))], radius=0.25)
    sides = {(round(b[2] - b[0], 6), round(b[3] - b[1], 6)) for b in boxes}
    assert len(sides) == 1                                   # one zoom throughout
    w, h = sides.pop()
    assert w < 120.0 / 10 and h < 20                         # the crowd, not its 120 m walk
    for s, b in enumerate(boxes):                            # everyone of a 30-strong crowd kept
        inside = (p[s, :, 0] >= b[0]) & (p[s, :, 0] <= b[2]) & (p[s, :, 1] >= b[1]) & (p[s, :, 1] <= b[3])
        assert inside.mean() >= 0.9, s
    centres = [(b[0] + b[2]) / 2 for b in boxes]
    assert centres[-1] - centres[0] > 100                     # it travels with them


def test_a_far_outlier_does_not_widen_the_focus_and_a_small_crowd_keeps_everyone():
    p = walking_crowd(n=39, outlier=(60.0, 80.0))
    boxes = plan.focus_boxes([p[s] for s in range(len(p))], radius=0.25)
    b = boxes[0]
    assert b[3] - b[1] < 20 and not (b[1] <= 80.0 <= b[3])   # the outlier is left out
    few = walking_crowd(n=3, spread=6.0)
    for s, b in enumerate(plan.focus_boxes([few[s] for s in range(len(few))], radius=0.25)):
        assert (few[s, :, 0] >= b[0]).all() and (few[s, :, 0] <= b[2]).all()
        assert (few[s, :, 1] >= b[1]).all() and (few[s, :, 1] <= b[3]).all()


def test_empty_planes_and_a_single_individual():
    one = [np.array([[5.0, 5.0]]), np.zeros((0, 2)), np.array([[7.0, 5.0]])]
    boxes = plan.focus_boxes(one, radius=0.5)
    assert len(boxes) == 3
    for b in boxes:
        assert b[2] - b[0] >= plan.MIN_SIDE_DISCS * 1.0 - 1e-9    # never a zero-size box
    assert boxes[0][0] < 5.0 < boxes[0][2] and boxes[2][0] < 7.0 < boxes[2][2]
    assert plan.focus_boxes([], 0.5) == []
    assert len(plan.focus_boxes([np.zeros((0, 2))] * 2, 0.5)) == 2


def test_plan_data_sends_a_focus_per_plane(ses):
    d = plan.plan_data(ses)
    assert len(d["focus"]) == len(d["planes"])
    x0, y0, x1, y1 = d["box"]
    for f in d["focus"]:
        assert f[2] > f[0] and f[3] > f[1]
