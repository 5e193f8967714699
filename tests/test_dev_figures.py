"""solver.dev.figures: the §6 figure cases are what their docstrings say
(sizes, geometry, collisions to resolve), and the benchmark rows report a run
that resolved them (on smaller cases here)."""
import numpy as np

from collision_common import dense_min_distance
from solver.dev import figures
from solver.dev.figures import fig8_two_groups, fig9_narrow_opening, postprocess_benchmarks


def test_fig8_two_mirrored_groups_meet_head_on():
    c = fig8_two_groups()
    g = c.graph
    assert g.N == 30 and g.motion.n_frames == 450 and g.T == 15 and g.V == 450
    P = g.motion.positions
    assert np.allclose(P[:, 15:, 1], P[:, :15, 1] + 0.25)
    assert np.allclose(P[:, 15:, 0] + P[:, :15, 0], 1.3 * 449 / 30)         # mirrored in x
    assert dense_min_distance(g, c.positions) < c.threshold == 0.8
    assert c.obstacles == []


def test_fig9_disc_of_25_and_an_opening_narrower_than_it():
    c = fig9_narrow_opening()
    g = c.graph
    assert g.N == 25 and c.threshold == 0.6
    north, south = c.obstacles
    gap = (north.center.imag - north.radius) - (south.center.imag + south.radius)
    assert np.isclose(gap, 1.2)
    width = np.ptp(g.motion.positions[0, :, 1])
    assert width > gap
    z = g.pos
    assert max(north.depth(z).max(), south.depth(z).max()) > 0          # some walk into a pillar


def test_benchmark_rows_report_resolved_runs(monkeypatch):
    small8, small9 = figures.fig8_two_groups, figures.fig9_narrow_opening
    monkeypatch.setattr(figures, "fig8_two_groups", lambda: small8(n_per_group=4, n_frames=150))
    monkeypatch.setattr(figures, "fig9_narrow_opening", lambda: small9(n_frames=241, gap=2.5, radius=1.0))
    small_walls = figures.walls_case
    monkeypatch.setattr(figures, "walls_case", lambda: small_walls(n_agents=24, n_frames=600))
    rows = postprocess_benchmarks()
    assert [r["name"] for r in rows] == ["fig8 two groups bumping", "fig9 narrow opening",
                                         "walls 200-gon, 10 holes"]
    for r in rows:
        assert r["reason"] == "resolved" and r["remaining collisions"] == 0
        assert r["remaining penetrations"] == 0 and r["iterations"] >= 1
        assert r["output frames clean"] is True
    assert rows[0]["individuals"] == 8 and rows[0]["frames"] == 150


def test_walls_case_is_the_issue_20_benchmark_and_meets_its_walls():
    c = figures.walls_case()
    g, (area,) = c.graph, c.obstacles
    assert g.N == 50 and g.motion.n_frames == 4000
    assert len(area.geometry.interiors) == 10 and len(area.geometry.exterior.coords) == 201
    a = area.with_radius(c.threshold / 2)
    d = a.depth(g.pos)
    assert (d > 0).sum() > 100                                  # people walk into pillars and walls
    ends = np.r_[[g.vid_at(0, n) for n in range(g.N)], [g.vid_at(g.T - 1, n) for n in range(g.N)]]
    assert (d[ends] < 0).all()                                  # held ends are clear: the pass can work
