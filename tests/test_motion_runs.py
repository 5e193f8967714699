"""A Motion stores each individual's run (first frame, length, samples): memory
follows the samples present, not frames x individuals.  The dense and the
runs constructions give the same Motion; the readers build the runs without
a dense table and give what a dense reading of the file gives; the checks
name the same individual and frame as before."""
import tracemalloc

import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import read_motion
from solver.motion import Motion, dense_of, runs_of

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "scenes" / "data"



def fill_gaps(positions, ids, interpolate, source_frame, name) -> int:
    """The dense fill the readers used before runs (the reference the runs path
    must equal): raise on, or fill, gaps in each individual's presence.

    positions : (F, N, 2), modified in place.  Returns the number of filled cells.
    """
    present = ~np.isnan(positions[..., 0])                     # (F, N)
    n_frames = present.shape[0]
    first = np.argmax(present, axis=0)                         # (N,)
    last = n_frames - 1 - np.argmax(present[::-1], axis=0)     # (N,)
    gappy = np.nonzero(present.sum(axis=0) != last - first + 1)[0]
    if gappy.size == 0:
        return 0
    if not interpolate:
        n = int(gappy[0])
        lo, hi = int(first[n]), int(last[n])
        missing = np.nonzero(~present[lo:hi + 1, n])[0] + lo
        stop = missing[0]
        while stop + 1 <= hi and not present[stop + 1, n]:
            stop += 1
        start = int(missing[0])
        more = f"; {gappy.size - 1} other individual(s) have gaps too" if gappy.size > 1 else ""
        raise StvizError(
            f"{name}: individual {ids[n]} is missing at frames {source_frame(start)}..{source_frame(stop)} "
            f"(frame indices {start}..{stop}) between its frames {source_frame(lo)} and "
            f"{source_frame(hi)}{more}; pass interpolate=True to fill gaps linearly")
    filled = 0
    for n in gappy:
        rows = np.arange(first[n], last[n] + 1)
        known = present[rows, n]
        t_known, t_fill = rows[known], rows[~known]
        for c in range(2):
            positions[t_fill, n, c] = np.interp(t_fill, t_known, positions[t_known, n, c])
        filled += t_fill.size
    return filled

def short_runs(n=20_000, frames=20_000, length=10, seed=0):
    rng = np.random.default_rng(seed)
    starts = rng.integers(0, frames - length, n)
    xy = rng.uniform(-50, 50, (n * length, 2))
    offsets = np.arange(n + 1) * length
    return Motion.from_runs(list(range(n)), starts, xy, 25.0, offsets=offsets, n_frames=frames)


def test_memory_follows_the_samples_not_frames_times_individuals():
    tracemalloc.start()
    try:
        m = short_runs()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert (m.n_frames, m.n_agents, m.n_samples) == (20_000, 20_000, 200_000)
    # dense would be 20 000 x 20 000 x 2 x 8 bytes = 6.4 GB
    assert m.nbytes < 4e6, m.nbytes
    assert peak < 20e6, peak                      # building it, too
    assert "positions" not in m._cache           # nothing built the dense table
    # what the editor's path asks of a Motion stays within the runs
    for derived in (m.window(5_000, 6_000), m.select(m.ids[::3]), m.with_(frame0=4), m.copy()):
        assert derived.nbytes <= m.nbytes and "positions" not in derived._cache
    w = m.window(5_000, 6_000)
    assert w.n_frames == 1000 and (w.starts + w.lengths <= 1000).all() and w.n_agents < 2000


@pytest.mark.parametrize("name", ["students003.txt", "crowds_zara01.txt"])
def test_dense_and_runs_constructions_are_the_same_motion(name):
    m = read_motion(DATA / name)
    P = m.positions
    d = Motion(P, m.ids, m.fps, m.frame0, m.source, m.meta)
    r = Motion.from_runs(m.ids, m.starts, [m.xy[a:b] for a, b in zip(m.offsets[:-1], m.offsets[1:])],
                         m.fps, m.frame0, m.source, m.meta, n_frames=m.n_frames)
    for x in (d, r):
        assert x.n_frames == m.n_frames
        for k in ("starts", "offsets"):
            np.testing.assert_array_equal(getattr(x, k), getattr(m, k))
        assert x.xy.tobytes() == m.xy.tobytes()                    # bit for bit
        assert x.positions.tobytes() == P.tobytes()
    # each run starts and ends on a sample, one per frame from its start
    assert not np.isnan(m.xy[m.offsets[:-1]]).any() and not np.isnan(m.xy[m.offsets[1:] - 1]).any()


def test_the_reader_gives_what_a_dense_reading_of_the_file_gives():
    raw = np.loadtxt(DATA / "students003.txt")
    frames, who, xy = raw[:, 0], raw[:, 1].astype(int), raw[:, 2:4]
    m = read_motion(DATA / "students003.txt")
    stride = m.meta["stride"]
    ids = list(dict.fromkeys(who.tolist()))
    col = {a: i for i, a in enumerate(ids)}
    F = int(round((frames.max() - frames.min()) / stride)) + 1
    P = np.full((F, len(ids), 2), np.nan)
    P[np.round((frames - frames.min()) / stride).astype(int), [col[a] for a in who]] = xy
    assert m.ids == ids and m.n_frames == F
    assert m.positions.tobytes() == P.tobytes()


def gappy_file(tmp_path, rows, name="g.txt"):
    p = tmp_path / name
    p.write_text("".join(f"{f} {a} {x} {y}\n" for f, a, x, y in rows))
    return p


def test_interpolated_gaps_equal_the_dense_fill(tmp_path):
    rng = np.random.default_rng(3)
    rows = []
    for a in range(6):
        s = int(rng.integers(0, 20))
        for f in range(s, s + 30):
            if f % 7 == a % 3 and f not in (s, s + 29):       # gaps inside, never at the ends
                continue
            rows.append((f * 10, a, *np.round(rng.uniform(-9, 9, 2), 3)))
    rows.sort()
    p = gappy_file(tmp_path, rows)
    with pytest.raises(StvizError, match=r"is missing at frames .*5 other individual\(s\) have gaps"):
        read_motion(p)
    m = read_motion(p, interpolate=True)
    # the same cells filled by the dense fill the readers used before
    P = np.full((m.n_frames, m.n_agents, 2), np.nan)
    for f, a, x, y in rows:
        P[f // 10 - m.frame0, m.index_of(a)] = (x, y)
    filled = fill_gaps(P, m.ids, True, str, "ref")
    assert filled == m.meta["interpolated"] > 0
    assert m.positions.tobytes() == P.tobytes()


def test_a_duplicate_row_hidden_by_a_gap_is_still_a_duplicate(tmp_path):
    # frames 0, 0, 20: as many rows as frames in the run (0..2), one cell twice
    p = gappy_file(tmp_path, [(0, 1, 0.0, 0.0), (0, 1, 1.0, 1.0), (0, 2, 5.0, 5.0), (10, 2, 5.0, 5.1),
                              (20, 1, 2.0, 2.0), (20, 2, 5.0, 5.2)])
    with pytest.raises(StvizError, match=r"duplicate rows for individual 1 at frame 0 \(lines 1 and 2\)"):
        read_motion(p, interpolate=True)


def test_short_runs_far_apart_in_time_are_not_too_large(tmp_path):
    # two individuals a million frames apart: 2 x 1 000 001 cells dense, 4 samples as runs
    p = gappy_file(tmp_path, [(0, 1, 0.0, 0.0), (1, 1, 0.1, 0.0), (1_000_000, 2, 1.0, 1.0),
                              (1_000_001, 2, 1.1, 1.0)])
    m = read_motion(p)
    assert (m.n_frames, m.n_samples) == (1_000_002, 4) and m.nbytes < 1000


@pytest.mark.parametrize("bad, message", [
    # (individual, sample, value) pairs; a runs frames 0..3, b frames 2..5, frame0 = 5
    ([(0, 3, np.nan), (1, 0, np.nan)], r"individual b frame 7: x or y missing"),      # b's is first in time
    ([(0, 3, np.inf), (1, 1, np.inf)], r"individual a frame 8: infinite position"),     # one frame: N order
    ([(1, 0, 2e9)], r"individual b frame 7: position \(2000000000(\.0)?, 2(\.0)?\) beyond"),
])
def test_the_checks_on_the_runs_name_the_first_bad_sample_by_frame(bad, message):
    xy = [np.ones((4, 2)), 2 * np.ones((4, 2))]
    for n, k, v in bad:
        xy[n][k, 0] = v
    with pytest.raises(StvizError, match=message):
        Motion.from_runs(["a", "b"], [0, 2], xy, 10, frame0=5)
    P = dense_of(6, [0, 2], [0, 4, 8], np.concatenate(xy))
    with pytest.raises(StvizError, match=message):          # the dense constructor says the same
        Motion(P, ["a", "b"], 10, frame0=5)


def test_from_runs_refuses_runs_outside_the_frames_and_bad_offsets():
    with pytest.raises(StvizError, match=r"individual 7's run \(frames 8\.\.9\) outside 0\.\.8"):
        Motion.from_runs([7], [8], [np.zeros((2, 2))], 10, n_frames=9)
    with pytest.raises(StvizError, match="outside"):
        Motion.from_runs([7], [-1], [np.zeros((2, 2))], 10)
    with pytest.raises(StvizError, match="offsets must rise"):
        Motion.from_runs([1, 2], [0, 0], np.zeros((3, 2)), 10, offsets=[0, 2, 1])
    with pytest.raises(StvizError, match="2 ids for 1 individuals"):
        Motion.from_runs([1, 2], [0], [np.zeros((1, 2))], 10)
    with pytest.raises(StvizError, match="duplicate individual ids"):
        Motion.from_runs([1, 1], [0, 0], [np.zeros((1, 2))] * 2, 10)


def test_nan_at_the_ends_of_a_run_is_cut_and_an_empty_run_is_absent():
    xy = np.array([[np.nan, np.nan], [1.0, 2.0], [np.nan, np.nan], [3.0, 4.0], [np.nan, np.nan]])
    m = Motion.from_runs(["a", "b"], [2, 5], [xy, np.full((2, 2), np.nan)], 10, n_frames=9)
    assert m.starts.tolist() == [3, 0] and m.lengths.tolist() == [3, 0]
    assert np.isnan(m.xy[1]).all() and m.xy[[0, 2]].tolist() == [[1, 2], [3, 4]]
    dense = Motion(m.positions, m.ids, 10)
    assert dense.starts.tolist() == [3, 0] and dense.xy.tobytes() == m.xy.tobytes()


def test_runs_arrays_are_read_only():
    m = short_runs(50, 100)
    for a in (m.starts, m.offsets, m.xy, m.positions):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1


def test_window_select_and_at_agree_with_the_dense_table():
    m = read_motion(DATA / "crowds_zara01.txt")
    P = m.positions
    w = m.window(100, 400)
    keep = ~np.isnan(P[100:400, :, 0]).all(axis=0)
    assert w.positions.tobytes() == np.ascontiguousarray(P[100:400][:, keep]).tobytes()
    ids = m.ids[::-5]
    assert m.select(ids).positions.tobytes() == \
        np.ascontiguousarray(P[:, [m.index_of(a) for a in ids]]).tobytes()
    rng = np.random.default_rng(0)
    f = rng.integers(-3, m.n_frames + 3, 5000)
    n = rng.integers(-2, m.n_agents + 2, 5000)
    inside = (f >= 0) & (f < m.n_frames) & (n >= 0) & (n < m.n_agents)
    got = m.at(f, n)
    assert np.isnan(got[~inside]).all()
    np.testing.assert_array_equal(got[inside], P[f[inside], n[inside]])
    tf, tn, txy = m.samples_by_frame()
    pf, pn = np.nonzero(~np.isnan(P[..., 0]))
    np.testing.assert_array_equal(tf, pf)
    np.testing.assert_array_equal(tn, pn)
    np.testing.assert_array_equal(txy, P[pf, pn])


def test_runs_of_and_dense_of_are_inverse_on_gappy_columns():
    rng = np.random.default_rng(5)
    P = rng.normal(size=(40, 9, 2))
    P[rng.random((40, 9)) < 0.4] = np.nan
    P[:, 3] = np.nan                                    # someone absent throughout
    s, o, xy = runs_of(P)
    assert dense_of(40, s, o, xy).tobytes() == P.tobytes()
    assert o[4] == o[3] and s[3] == 0
