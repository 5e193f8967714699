"""Issue 6: the bundled figure scenes (scenes/fig*.toml) show the paper's claims.

Every scene replays its source motion (JuPedSim output, scenes/motions/) and
edit list with solver.scene; the numbers come from solver.metrics.  A variant
of a scene (another [solver] weight, the edit list without its last op) is
made by editing ``scene.doc`` and calling ``scene_from_doc``.  The margins
below were measured on these files (they replay bit for bit).

* Fig. 3: scale compensation lowers the scale error of the formation.
* Fig. 5: with the spatiotemporal term (beta > 0) the formation turns with its
  heading; without it (beta = 0) it does not.
* Figs. 7, 8, 9: collisions (and obstacle penetrations) before the pass, none
  after it -- by the pass's own count, by scene_metrics' frame check, and by
  an independent check here in continuous time between the output frames.
* Fig. 10: time warping brings the speeds of stretched trajectories back
  towards the original ones.
"""
import functools
import gzip
import hashlib
import json

import numpy as np
import pytest
from conftest import SCENES

from solver.scene.measures import scene_metrics
from solver.post.postprocess import check_frames
from solver.scene.document import load_scene
from solver.scene.replay import run_scene
from solver.post.timewarp import speed_deviation, time_warp

MOTIONS = SCENES / "motions"

# source motion -> (individuals, frames) of the figure cases
SOURCES = {"fig3": (5, 301), "fig5": (9, 301), "fig7": (5, 301), "fig9": (25, 601),
           "fig10": (8, 301)}


def variant(name, solver=None, drop_last=False):
    """scenes/NAME.toml, optionally with [solver] overrides or without its last edit."""
    s = load_scene(SCENES / f"{name}.toml")
    if solver is None and not drop_last:
        return s
    return s.with_layers(solver={**s.solver, **(solver or {})},
                         post=s.post[:-1] if drop_last else s.post)


@functools.cache
def run(name, solver=(), drop_last=False):
    """(SceneResult, metrics) of a variant, each run once per test session."""
    r = run_scene(variant(name, dict(solver) or None, drop_last))
    return r, scene_metrics(r)


# ---------------------------------------------------------------------------
# an independent check of the output frames, in continuous time
# ---------------------------------------------------------------------------

def closest_pair_between_frames(P):
    """Smallest distance of any two individuals over continuous time, moving
    linearly between consecutive frames of P (F, N, 2): exact per interval."""
    N = P.shape[1]
    i, j = np.triu_indices(N, 1)
    r0 = P[:-1, i] - P[:-1, j]                     # (F-1, pairs, 2)
    dr = (P[1:, i] - P[1:, j]) - r0
    dd = (dr ** 2).sum(axis=2)
    s = np.clip(-(r0 * dr).sum(axis=2) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    r = r0 + s[..., None] * dr
    return float(np.sqrt((r ** 2).sum(axis=2)).min())


def deepest_into_obstacles(P, obstacles_doc, substeps=16):
    """Largest depth of any point inside any obstacle of the scene file
    (circles and convex polygons, read from the TOML itself), between
    consecutive frames: exact for circles, `substeps` per interval for polygons;
    negative when everyone stays outside."""
    deepest = -np.inf
    a, b = P[:-1].reshape(-1, 2), P[1:].reshape(-1, 2)
    for ob in obstacles_doc:
        if ob["type"] == "circle":
            c = np.asarray(ob["center"], float)
            d = b - a
            dd = (d ** 2).sum(axis=1)
            s = np.clip(((c - a) * d).sum(axis=1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
            q = a + s[:, None] * d
            depth = ob["radius"] - np.sqrt(((q - c) ** 2).sum(axis=1))
        else:
            poly = np.asarray(ob["points"], float)
            if np.cross(poly[1] - poly[0], poly[2] - poly[1]) < 0:
                poly = poly[::-1]                  # counter-clockwise
            e0, e1 = poly, np.roll(poly, -1, axis=0)
            t = np.linspace(0.0, 1.0, substeps + 1)
            q = (a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 2)
            edge = e1 - e0
            n = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1)[:, None]
            out = ((q[:, None] - e0[None]) * n[None]).sum(axis=2)      # > 0 outside an edge
            depth = -out.max(axis=1)
        deepest = max(deepest, float(depth.max()))
    return deepest


# ---------------------------------------------------------------------------
# the sources: JuPedSim output, committed with their sidecars
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", SOURCES)
def test_figure_sources_are_small_simulated_and_match_their_sidecar(name):
    meta = json.loads((MOTIONS / f"{name}.json").read_text())
    data = (MOTIONS / meta["file"]).read_bytes()
    assert len(data) < 200_000 and meta["compression"] == "gzip"
    assert hashlib.sha256(data).hexdigest() == meta["sha256"]
    assert hashlib.sha256(gzip.decompress(data)).hexdigest() == meta["csv_sha256"]
    assert meta["simulator"] == "JuPedSim" and meta["generator"] == "scenes/generate.py"
    assert (meta["individuals"], meta["frames"]) == SOURCES[name] and meta["fps"] == 30
    m = run(name)[0].original
    assert m.positions.shape == (meta["frames"], meta["individuals"], 2) and m.present.all()
    assert np.array_equal(m.positions, np.round(m.positions, 3))
    step = np.hypot(*np.diff(m.positions, axis=0).transpose(2, 0, 1)) * m.fps
    assert 1.1 < step.mean(axis=0).min() and step.mean(axis=0).max() < 1.5   # marching at ~1.3 m/s
    heading = m.positions[-1].mean(axis=0) - m.positions[0].mean(axis=0)
    assert heading[0] > 12 and abs(heading[1]) < 0.1                        # straight along +x
    assert closest_pair_between_frames(m.positions) > 0.7                     # no collision in the source


# ---------------------------------------------------------------------------
# Fig. 3: scale compensation
# ---------------------------------------------------------------------------

def test_fig3_scale_compensation_lowers_the_scale_error(snapshot):
    r, with_ = run("fig3")
    _, without = run("fig3", (("scale_compensation", False),))
    a, b = with_["stages"][0], without["stages"][0]
    assert a["constraint_residual"] < 1e-9 and b["constraint_residual"] < 1e-9
    # step 1 is the same Laplacian deformation in both: triangles ~15 % off in area
    assert a["scale_error_step1"] == pytest.approx(b["scale_error_step1"], abs=1e-12)
    assert b["scale_error_final"] == b["scale_error_step1"]
    snapshot("fig3.scale_error_step1", b["scale_error_step1"])
    # step 2 (Fig. 3c) halves it
    snapshot("fig3.scale_error_final", a["scale_error_final"])
    assert a["scale_error_final"] < 0.6 * b["scale_error_final"]
    g = r.stages[0].graph
    P = r.motion.positions[g.sample_frames]
    np.testing.assert_allclose(P[10, r.motion.index_of(1)], [5.0, 5.0], atol=1e-9)   # the drag holds
    np.testing.assert_allclose(P[0], r.original.positions[0], atol=1e-9)             # the pinned plane


# ---------------------------------------------------------------------------
# Fig. 5: the spatiotemporal term
# ---------------------------------------------------------------------------

def _turn_deg(r):
    """How far the group's heading turned at the last plane (degrees)."""
    g = r.stages[0].graph
    P, P0 = r.motion.positions[g.sample_frames], r.original.positions[g.sample_frames]
    v, v0 = P[-1].mean(0) - P[-2].mean(0), P0[-1].mean(0) - P0[-2].mean(0)
    return float(np.degrees(abs(np.angle(complex(*v) / complex(*v0)))))


def test_fig5_formation_follows_its_heading_only_with_the_spatiotemporal_term():
    r1, with_st = run("fig5")
    r0, without = run("fig5", (("beta", 0.0),))
    assert r1.scene.solver["beta"] == 1.0 and r0.scene.solver["beta"] == 0.0
    assert _turn_deg(r1) > 20 and _turn_deg(r0) > 15          # the drag turns the group (25, 18 deg)
    gap1, gap0 = with_st["stages"][0]["heading_gap_deg"], without["stages"][0]["heading_gap_deg"]
    assert gap1 < 1.0                                          # measured 0.34 deg (Fig. 5b)
    assert gap0 > 30.0                                         # measured 39 deg (Fig. 5c)
    for m in (with_st, without):
        assert m["stages"][0]["constraint_residual"] < 1e-9


# ---------------------------------------------------------------------------
# Figs. 7, 8, 9: collisions and obstacles
# ---------------------------------------------------------------------------

# name -> (pair frames before the pass at least, penetration frames before at least)
COLLISION_SCENES = {"fig7": (40, 0), "fig8": (100, 0), "fig9": (0, 150)}


@pytest.mark.parametrize("name", COLLISION_SCENES)
def test_collision_scenes_have_contacts_before_the_pass_and_none_after(name):
    r, m = run(name)
    s = r.scene
    assert s.operations[-1]["op"] == "collisions"
    before = check_frames(run(name, drop_last=True)[0].motion, s.threshold, s.obstacles)
    pairs, inside = COLLISION_SCENES[name]
    assert before["pair_frames"] >= pairs and before["inside_frames"] >= inside
    assert before["pair_frames"] + before["inside_frames"] > 0
    post = m["postprocess"][0]
    assert post["reason"] == "resolved"
    assert post["remaining_collisions"] == 0 and post["remaining_penetrations"] == 0
    c = m["clearance"]
    assert c["collision_frames"] == 0 and c["penetration_frames"] == 0
    assert c["min_pair_distance"] >= s.threshold


@pytest.mark.parametrize("name", COLLISION_SCENES)
def test_collision_scenes_are_clean_in_continuous_time(name):
    """Independent of solver.post.postprocess: every pair, at every instant between
    the output frames, keeps the scene's threshold, and nobody is inside an
    obstacle as the scene file draws it."""
    r, _ = run(name)
    P = r.motion.positions
    assert np.isfinite(P).all() and P.shape == r.original.positions.shape
    assert closest_pair_between_frames(P) >= r.scene.threshold
    obstacles = r.scene.doc.get("obstacles", [])
    assert bool(obstacles) == (name == "fig9")
    if obstacles:
        assert deepest_into_obstacles(P, obstacles) < 0.0
        assert deepest_into_obstacles(r.original.positions, obstacles) > 1.5   # the source walks into them


def test_fig7_squeezed_row_keeps_its_lanes():
    r, m = run("fig7")
    before = run("fig7", drop_last=True)[0].motion
    assert check_frames(before, 0.7)["closest"] < 0.4          # bodies overlap after the squeeze
    mid = r.motion.positions[150, :, 1]
    assert np.all(np.diff(mid) < 0)                            # still in order 1 (left) .. 5
    assert np.ptp(mid) < 0.6 * np.ptp(r.original.positions[150, :, 1])   # and squeezed
    assert m["postprocess"][0]["passes"] <= 20


def test_fig8_threshold_sits_between_the_sources_closest_approach_and_its_start(snapshot):
    r, _ = run("fig8")
    src = r.original.positions
    assert r.scene.threshold == 0.65
    closest = check_frames(r.original, 0.65)["closest"]
    assert closest < 0.65                                     # the source collides
    snapshot("fig8.source_closest", closest)
    assert check_frames(r.original.window(0, 1), 0.65)["closest"] > 0.65   # the held first frame
    np.testing.assert_allclose(r.motion.positions[0], src[0], atol=1e-12)   # formations held
    g = r.post[0]["graph"]
    last = g.sample_frames[-1]
    np.testing.assert_allclose(r.motion.positions[last], src[last], atol=1e-12)


def test_fig9_group_elongates_through_the_opening(snapshot):
    r, _ = run("fig9")
    P, P0 = r.motion.positions, r.original.positions
    for k in range(P.shape[1]):                                # everyone passes x = 0 ...
        x = P[:, k, 0]
        f = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
        assert len(f) == 1 and abs(P[f[0], k, 1]) < 0.5        # ... through the 1 m opening
    length = lambda Q: max(np.ptp(Q[f, :, 0]) for f in range(200, 400))
    snapshot("fig9.source_length", length(P0))
    assert length(P) > 1.6 * length(P0)                        # measured 7.2 m
    width = np.ptp(P[:, :, 1], axis=1)
    f = int(np.argmin(width))                                  # funnelled: 5.4 m -> 2.0 m
    assert width[f] < 0.45 * np.ptp(P0[f, :, 1])


def test_collision_scenes_replay_bit_for_bit():
    for name in ("fig7", "fig9"):
        again = run_scene(load_scene(SCENES / f"{name}.toml"))
        assert np.array_equal(again.motion.positions, run(name)[0].motion.positions)


# ---------------------------------------------------------------------------
# Fig. 10: time warping
# ---------------------------------------------------------------------------

def test_fig10_time_warp_brings_stretched_speeds_back(snapshot):
    """Eq. 12 on the scene's edit, against the source: the drag makes the group
    walk ~1.8x faster in the first half; warping slows that half down."""
    r, m = run("fig10", drop_last=True)
    assert m["speed_ratio"]["mean"] > 1.2                           # stretched (Fig. 10b)
    snapshot("fig10.speed_ratio_mean", m["speed_ratio"]["mean"])
    st = r.stages[0]
    g, z = st.graph, st.editor.positions           # g holds the source's planes
    tw = time_warp(g, z)
    before = float(np.nanmean(speed_deviation(g, z)))
    after = float(np.nanmean(speed_deviation(g, z, tw.times)))
    snapshot("fig10.speed_deviation_before", before)
    snapshot("fig10.speed_deviation_after", after)
    assert after < 0.25 * before
    assert tw.energy_after < 0.05 * tw.energy_before
    assert tw.times[-1] > 1.2 * g.times[-1]                        # 10 s become longer
    snapshot("fig10.warped_duration", tw.times[-1])
    assert tw.intervals[:5].min() > 1.6 and abs(tw.intervals[-2:] - 1.0).max() < 0.1


def test_fig10_scene_timewarp_lowers_speed_deviation():
    r, m = run("fig10")
    post = m["postprocess"][0]
    assert post["op"] == "timewarp"
    assert post["speed_deviation_before"] > 0.5
    assert post["speed_deviation_after"] < 0.25 * post["speed_deviation_before"]
    assert r.motion.n_frames > 400
