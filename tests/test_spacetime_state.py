"""stviz/spacetime/state.py: the moment (time -> nearest plane, clamped;
between planes the glyphs sit between their vertices), hover and markers
(each marker mesh holds exactly its vertices, and follows an update)."""
from __future__ import annotations

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from spacetime_common import builder, gap_graph, graph, present  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


def test_set_time_picks_the_nearest_plane_and_none_the_middle():
    g = graph()
    pl, b = builder(g)
    assert b.sample == g.T // 2                               # options.time None: the middle
    for t in [g.times[0], g.times[1] - 1e-3, g.times[1] + 0.4 * (g.times[2] - g.times[1]), g.times[-1]]:
        s = b.set_time(t)
        assert s == int(np.argmin(np.abs(g.times - t))) == b.sample
        assert b.time == pytest.approx(g.times[s])
    assert b.set_time(None) == g.T // 2
    pl.close()


@pytest.mark.parametrize("sample,expect", [(-5, 0), (0, 0), (99, 6)])
def test_set_sample_clamps(sample, expect):
    pl, b = builder(graph())
    assert b.set_sample(sample) == expect == b.sample
    pl.close()


def test_a_moment_between_planes_puts_the_glyphs_between_the_vertices():
    g = graph()
    pl, b = builder(g)
    t = g.times[2] + 0.25 * (g.times[3] - g.times[2])
    b.set_time_continuous(t)
    pts = b.meshes["glyph_points"].points
    a, c = g.vid[2], g.vid[3]
    want = 0.75 * g.pos[a] + 0.25 * g.pos[c]
    assert len(pts) == g.N
    assert np.allclose(np.sort(pts[:, 0]), np.sort(want.real))
    assert np.allclose(pts[:, 2], b.z_of(t))
    assert np.allclose(b.meshes["highlight"].points[:, 2], b.z_of(t))
    pl.close()


@pytest.mark.parametrize("t", [-10.0, 1e9])
def test_a_moment_outside_the_clip_is_clamped(t):
    g = graph()
    pl, b = builder(g)
    b.set_time_continuous(t)
    assert g.times[0] <= b.time <= g.times[-1]
    assert b.time == pytest.approx(g.times[0] if t < 0 else g.times[-1])
    pl.close()


def test_an_individual_leaving_between_planes_shows_until_half_way():
    g = gap_graph()                                            # individual 1: planes 0-2 only
    pl, b = builder(g)
    t2, t3 = g.times[2], g.times[3]
    b.set_time_continuous(t2 + 0.4 * (t3 - t2))
    assert len(b.meshes["glyph_points"].points) == 5
    b.set_time_continuous(t2 + 0.6 * (t3 - t2))
    assert len(b.meshes["glyph_points"].points) == 4
    pl.close()


def test_time_label_says_the_plane_and_who_is_present():
    g = gap_graph()
    pl, b = builder(g)
    b.set_sample(5)
    text = b.actors["time_label"].GetText(2)                  # upper left
    assert f"plane 6 of {g.T}" in text and f"{len(present(g, 5))} present / {g.N}" in text
    pl.close()


def test_markers_hold_exactly_their_vertices_and_follow_an_update():
    g = graph()
    pl, b = builder(g)
    b.set_markers(pinned=[4, 2], dragged=[7], selected=(), picked=9)
    for kind, vs in {"pinned": [2, 4], "dragged": [7], "picked": [9], "selected": []}.items():
        pts = b.meshes[kind].points
        assert len(pts) == len(vs), kind
        if vs:
            assert np.allclose(pts, b.xyz(b.positions)[vs]), kind
    b.set_markers(pinned=[4])                                  # the others cleared
    assert len(b.meshes["pinned"].points) == 1 and len(b.meshes["dragged"].points) == 0
    assert len(b.meshes["picked"].points) == 0
    new = b.positions + 1.5
    b.update(new)
    assert np.allclose(b.meshes["pinned"].points[0, :2], [new[4].real, new[4].imag])
    pl.close()


def test_hover_on_and_off():
    pl, b = builder(graph())
    b.set_hover(3)
    assert np.allclose(b.meshes["hover"].points, b.xyz(b.positions)[[3]])
    b.set_hover(None)
    assert len(b.meshes["hover"].points) == 0
    b.set_markers(hover=5)
    assert np.allclose(b.meshes["hover"].points, b.xyz(b.positions)[[5]])
    b.set_markers()                                            # hover was shown: now cleared
    assert len(b.meshes["hover"].points) == 0
    pl.close()


def test_the_plan_view_draws_a_disc_per_present_individual_and_their_trails():
    g = gap_graph()
    pl, b = builder(g, trail=10.0)
    b.camera("plan")
    b.set_sample(5)
    discs = b.meshes["disc_points"].points
    assert len(discs) == len(present(g, 5)) == 4
    trails = b.meshes["trails"]
    assert trails.n_cells == 4                                 # one trail each, the absent one has none
    for k in range(trails.n_cells):
        p = trails.points[trails.get_cell(k).point_ids]
        assert len(p) == 6 + 1                                 # planes 0..5, then the moment
        assert np.all(np.diff(p[:, 0]) >= -1e-9)              # two_rows walks towards +x
    b.set_markers(pinned=[int(g.vid[5, 0])])
    assert np.allclose(b.meshes["plan_pinned"].points[:, 2], b.z_of(b.time), atol=0.01 * b.spacing)
    pl.close()
