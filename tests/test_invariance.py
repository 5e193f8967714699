"""Issue 10, numerics that must not depend on where the data is: the same edit
on UTM-sized coordinates, a rigid motion of every constraint on data with
degenerate features, step 2's energy, and which constraints a conflict names."""
import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.features import (edge_matrix, feature_matrix, fit_rotations, spatial_features,
                             spatiotemporal_features, temporal_features)
from solver.io import read_motion
from solver.motion import Motion
from solver.dev.synth import marching_group

from conftest import data_file

UTM = np.array([5e5, 4e6])          # x ~ 500 km east, y ~ 4000 km north


@pytest.fixture(scope="module")
def zara():
    return read_motion(data_file("crowds_zara01.txt")).window(0, 100)


def _shifted(m, offset):
    return Motion(m.positions + offset, m.ids, m.fps, m.frame0)


@pytest.mark.parametrize("name", ["crowds_zara01.txt", "students003.txt"])
@pytest.mark.parametrize("offset", [UTM, 10 * UTM])
def test_triangulation_does_not_depend_on_a_global_offset(name, offset):
    m = read_motion(data_file(name))
    g0, g1 = MotionGraph(m), MotionGraph(_shifted(m, offset))
    assert np.array_equal(g0.formation_edges, g1.formation_edges)
    assert np.array_equal(g0.triangles, g1.triangles)
    assert len(g0.triangles) > 1000


def test_rotation_fit_does_not_depend_on_a_global_offset():
    rng = np.random.default_rng(0)
    tri = rng.standard_normal((200, 3)) + 1j * rng.standard_normal((200, 3))
    centred = tri - tri.mean(axis=1, keepdims=True)
    moved = np.exp(0.3j) * tri + 0.01 * (rng.standard_normal((200, 3)) + 1j * rng.standard_normal((200, 3)))
    groups = np.arange(600).reshape(200, 3)
    r0 = fit_rotations(groups, centred, moved.ravel())
    r1 = fit_rotations(groups, centred, moved.ravel() + complex(*UTM))
    assert np.max(np.abs(r1 - r0)) < 1e-9
    assert np.max(np.abs(fit_rotations(groups, centred, tri.ravel() + complex(*UTM)) - 1)) < 1e-9


def _edit(m, drag=3j):
    g = MotionGraph(m, sample_every=2)
    ed = Editor(g)
    for n in np.nonzero(g.vid[0] >= 0)[0]:
        ed.pin(g.ids[n], 0)
    n = int(np.nonzero((g.vid >= 0).all(axis=0))[0][0])
    v = g.vid[g.T - 1, n]
    ed.drag(g.ids[n], g.T - 1, g.pos[v] + drag)
    return ed.solve(), g


def test_an_edit_on_utm_coordinates_is_the_same_edit_plus_the_offset(zara):
    P0, _ = _edit(zara)
    P1, _ = _edit(_shifted(zara, UTM))
    assert np.array_equal(np.isnan(P0), np.isnan(P1))
    assert np.nanmax(np.abs(P1 - (P0 + UTM))) <= 1e-6
    assert np.nanmax(np.abs(P0 - MotionGraph(zara, sample_every=2).to_array(
        MotionGraph(zara, sample_every=2).pos))) > 1.0           # the edit moved people


def test_a_no_op_edit_on_utm_coordinates_moves_nothing(zara):
    P, g = _edit(_shifted(zara, UTM), drag=0)
    assert np.nanmax(np.abs(P - g.to_array(g.pos))) <= 1e-9


# -- degenerate features --------------------------------------------------------------------
def _degenerate_motion(frames=121):
    """Agent 0 back at the same spot two samples later, after an excursion (a
    temporal feature with coinciding ends); agent 5 now where agent 4 stood a
    sample ago (a spatiotemporal one)."""
    m = marching_group(6, frames, fps=30, jitter=0.05, seed=1)
    P = m.positions.copy()
    last = frames - 1
    P[last if frames == 61 else 90, 0] = P[0 if frames == 61 else 30, 0]
    P[30 if frames == 61 else 60, 0] = P[0 if frames == 61 else 30, 0] + (0.6, 0.4)
    if frames != 61:
        P[60, 5] = P[30, 4]
    return Motion(P, m.ids, m.fps)


@pytest.mark.parametrize("frames", [121, 61])      # the frame found nearby; none to be found
@pytest.mark.parametrize("steps", [True, False])
def test_rigidly_moved_constraints_move_degenerate_data_rigidly(frames, steps):
    g = MotionGraph(_degenerate_motion(frames), sample_every=30)
    tf, sf = temporal_features(g), spatiotemporal_features(g)
    if frames == 121:                 # both patterns occur, and each found a frame nearby
        assert not tf.degenerate.any() and not sf.degenerate.any()
        assert len(tf) and len(sf)
    else:                             # three samples: no frame nearby, the ends kept together
        assert tf.returning.sum() == 1
    worst = 0.0
    for angle, shift in ((0.7, 3 - 2j), (-2.0, 10 + 4j), (np.pi / 2, 0)):
        ed = Editor(g, scale_compensation=steps)
        target = np.exp(1j * angle) * g.pos + shift
        for a, s in ((1, 0), (3, g.T - 1), (2, g.T // 2), (4, 1)):
            v = g.vertex(a, s)
            ed.pin(a, s, at=(target[v].real, target[v].imag))
        ed.solve()
        worst = max(worst, float(np.max(np.abs(ed.positions - target))))
    assert worst < 1e-9            # the midpoint form left this 8 cm off rigid


def test_standing_still_keeps_the_midpoint_form():
    m = marching_group(4, 91, fps=30)
    P = m.positions.copy()
    P[:, 0] = P[0, 0]
    g = MotionGraph(Motion(P, m.ids, m.fps))
    tf = temporal_features(g)
    assert tf.degenerate.sum() == g.T - 2 and not tf.returning.any()


# -- step 2's energy --------------------------------------------------------------------------
def test_energy_of_step_2_is_what_step_2_minimizes():
    g = MotionGraph(marching_group(12, 241, fps=30, path="s", jitter=0.05, seed=3))
    ed = Editor(g)
    ed.pin(0, 0)
    ed.pin(11, 0)
    v = g.vertex(5, g.T - 1)
    ed.drag(5, g.T - 1, g.pos[v] + 2 + 1j)
    ed.solve()
    e2 = ed.energy(step=2)
    # independent form of Eq. 9-10: |u' - v' - r (u - v)|^2 / l2 over the spatial edges
    # (r the rotation fitted to the last solve's step 1, Eq. 8) plus the temporal terms,
    # from the feature matrices themselves
    d = ed.d
    fS = spatial_features(g)
    trip = np.sort(np.stack([fS.u, fS.v, fS.w], axis=1), axis=1)
    groups, of = np.unique(trip, axis=0, return_inverse=True)
    of = np.asarray(of).ravel()
    grp = g.pos[groups]
    r = fit_rotations(groups, grp - grp.mean(axis=1, keepdims=True), g.pos + ed.d1)
    p = g.pos
    tgt = (np.r_[r[of], r[of]] - 1) * np.r_[p[fS.u] - p[fS.v], p[fS.w] - p[fS.v]]
    A_T = feature_matrix(temporal_features(g), g.V)
    A_ST = feature_matrix(spatiotemporal_features(g), g.V)
    direct = (np.sum(np.abs(edge_matrix(fS, g.V) @ d - tgt) ** 2)
              + ed.alpha2 * np.sum(np.abs(A_T @ d) ** 2)
              + ed.beta2 * np.sum(np.abs(A_ST @ d) ** 2)) / ed.l2
    assert e2 == pytest.approx(direct, rel=1e-12)
    assert e2 < float(np.vdot(d, ed.L2 @ d).real)          # the old reading (no targets) is not E2
    rng = np.random.default_rng(0)
    free = np.ones(g.V, bool)
    free[list(ed.fixed)] = False
    for _ in range(10):                                   # minimal among feasible moves
        dz = np.zeros(g.V, complex)
        dz[free] = rng.standard_normal(free.sum()) + 1j * rng.standard_normal(free.sum())
        for eps in (1e-2, 1e-4):
            assert ed.energy(ed.positions + eps * dz, step=2) > e2
    assert ed.energy(step=1) == pytest.approx(
        float(np.vdot(ed.d, ed.L1 @ ed.d).real), rel=1e-12)
    with pytest.raises(StvizError, match="step must be 1 or 2"):
        ed.energy(step=3)


# -- which constraints a conflict names -------------------------------------------------------
@pytest.mark.parametrize("build, named, not_named", [
    (lambda ed: (ed.pin(7, 0), ed.pin(6, 2), ed.constrain_relative(1, 2, 1), ed.constrain_relative(2, 1, 1)),
     ["relative position of individual 1 to 2 at plane 2", "relative position of individual 2 to 1 at plane 2"],
     ["pin"]),
    (lambda ed: (ed.pin(7, 0), ed.pin(1, 1), ed.pin(2, 1), ed.pin(5, 2), ed.constrain_relative(1, 2, 1)),
     ["pin of individual 1 at plane 2", "pin of individual 2 at plane 2", "relative position of individual 1 to 2"],
     ["individual 7", "individual 5"]),
    (lambda ed: (ed.pin(7, 0), ed.pin(3, 1), ed.constrain_line(3, 1, (0, 0), (1, 0)), ed.pin(5, 2)),
     ["pin of individual 3 at plane 2", "line constraint on individual 3 at plane 2"], ["individual 7", "individual 5"]),
    (lambda ed: (ed.pin(7, 0), ed.constrain_velocity(3, 1, (1, 0)), ed.constrain_relative(3, 4, 1),
                 ed.constrain_relative(3, 4, 2), ed.constrain_velocity(4, 1, (1, 0)), ed.pin(5, 2)),
     ["velocity of individual 3 at plane 2", "relative position of individual 3 to 4 at plane 2",
      "relative position of individual 3 to 4 at plane 3", "velocity of individual 4 at plane 2"], ["pin"]),
])
def test_a_conflict_names_the_dependent_constraints_and_no_others(build, named, not_named):
    g = MotionGraph(marching_group(8, 91, fps=30, seed=2))
    ed = Editor(g)
    build(ed)
    with pytest.raises(StvizError, match="redundant or conflicting") as e:
        ed.solve()
    msg = str(e.value)
    assert all(w in msg for w in named), msg
    assert not any(w in msg for w in not_named), msg
