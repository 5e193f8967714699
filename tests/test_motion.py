"""solver.motion: the Motion contract through its public API (constructor from a
dense (F, N, 2) array, shape, ids, fps, present, times, window, select, with_,
index_of) and as_complex / as_xy."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.motion import Motion, as_complex, as_xy


def sample():
    F, N = 6, 3
    P = np.arange(F * N * 2, dtype=float).reshape(F, N, 2)
    P[:2, 2] = np.nan          # individual "c" arrives at frame 2
    P[5, 0] = np.nan           # individual 10 leaves after frame 4
    return Motion(P, [10, 11, "c"], 25.0, frame0=100, source="s.csv")


def test_shape_ids_fps_present_times():
    m = sample()
    assert (m.n_frames, m.n_individuals) == (6, 3)
    assert m.ids == [10, 11, "c"] and m.fps == 25.0 and m.frame0 == 100
    assert m.present.shape == (6, 3)
    assert m.present.sum(axis=0).tolist() == [5, 6, 4]
    assert not m.present[:2, 2].any() and m.present[2:, 2].all()
    assert np.allclose(m.times, np.arange(6) / 25.0)


def test_positions_are_read_only_and_the_callers_array_stays_writable():
    P = np.zeros((3, 2, 2))
    m = Motion(P, [1, 2], 10)
    with pytest.raises(ValueError):
        m.positions[0, 0, 0] = 1
    P[0, 0, 0] = 5                      # the caller's own flags are untouched
    with pytest.raises(Exception):
        m.fps = 3                       # frozen


def test_index_of_compares_as_read_then_as_string():
    m = sample()
    assert m.index_of(11) == 1 and m.index_of("11") == 1 and m.index_of("c") == 2
    with pytest.raises(StvizError, match=r"s\.csv.*no individual with id 12"):
        m.index_of(12)


def test_window_keeps_rows_and_drops_individuals_absent_throughout():
    m = sample()
    w = m.window(0, 2)
    assert w.ids == [10, 11] and w.n_frames == 2 and w.frame0 == 100
    assert np.array_equal(w.positions, m.positions[0:2, :2])
    w = m.window(5, 6)
    assert w.ids == [11, "c"] and w.frame0 == 105
    assert np.array_equal(w.positions[0], m.positions[5, 1:])
    for bad in ((0, 0), (-1, 2), (3, 7), (4, 2)):
        with pytest.raises(StvizError, match="frame window"):
            m.window(*bad)


def test_select_orders_individuals_and_carries_clip_names():
    m = sample().with_(clip=("a", "b", "z"))
    s = m.select(["c", 10])
    assert s.ids == ["c", 10] and s.clip == ("z", "a")
    assert np.array_equal(s.positions[:, 0], m.positions[:, 2], equal_nan=True)
    assert np.array_equal(s.positions[:, 1], m.positions[:, 0], equal_nan=True)
    assert m.window(0, 2).clip == ("a", "b")
    assert m.present_throughout().ids == [11]


def test_with_builds_a_new_checked_motion_and_drops_a_clip_that_no_longer_fits():
    m = Motion(np.zeros((2, 2, 2)), [1, 2], 10, clip="walk")
    assert m.clip == ("walk", "walk")
    n = m.with_(frame0=7)
    assert n.frame0 == 7 and m.frame0 == 0 and n.clip == m.clip
    assert m.with_(positions=np.zeros((2, 1, 2)), ids=[1]).clip is None
    with pytest.raises(StvizError, match="ids"):
        m.with_(ids=[1])
    c = m.copy()
    assert c.positions is not m.positions and np.array_equal(c.positions, m.positions)


def test_legacy_meta_clip_moves_to_the_field():
    m = Motion(np.zeros((1, 2, 2)), [1, 2], 10, meta={"clip": "x", "stride": 2})
    assert m.clip == ("x", "x") and m.meta == {"stride": 2}


@pytest.mark.parametrize("P, ids, fps, msg", [
    (np.zeros((2, 2)), [1], 10, r"\(F, N, 2\)"),
    (np.zeros((2, 2, 3)), [1, 2], 10, r"\(F, N, 2\)"),
    (np.zeros((2, 2, 2)), [1], 10, "1 ids for 2 individuals"),
    (np.zeros((2, 2, 2)), [1, 1], 10, "duplicate"),
    (np.zeros((2, 1, 2)), [1], 0, "fps"),
    (np.zeros((2, 1, 2)), [1], float("nan"), "fps"),
    (np.array([[[0.0, np.nan]]]), [7], 10, "individual 7 frame 0: x or y missing"),
    (np.array([[[0.0, 0]], [[np.inf, 0]]]), [7], 10, "individual 7 frame 1: infinite"),
    (np.array([[[1e12, 0]]]), ["q"], 10, "individual q frame 0: position"),
])
def test_bad_input_is_named(P, ids, fps, msg):
    with pytest.raises(StvizError, match=msg):
        Motion(P, ids, fps, source="f.txt")


def test_clip_names_must_match_the_individuals():
    with pytest.raises(StvizError, match="2 clip names for 3"):
        Motion(np.zeros((1, 3, 2)), [1, 2, 3], 10, clip=("a", "b"))


def test_as_complex_and_as_xy_round_trip_with_nan():
    P = np.array([[[1.0, 2.0], [np.nan, np.nan]]])
    z = as_complex(P)
    assert z.shape == (1, 2) and z[0, 0] == 1 + 2j and np.isnan(z[0, 1])
    assert np.array_equal(as_xy(z), P, equal_nan=True)
