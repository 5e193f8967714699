"""Issue 17 item 4: the writers that went through the dense (F, N, 2) array --
JuPedSim SQLite (with its headings), PedPy's TrajectoryData, the ParaView
series -- work run by run: the same rows as the dense formulas on motions where
people come and go, stand still and leave gaps, with memory following the
samples, not frames x individuals."""
import sqlite3
import tracemalloc

import numpy as np
import pytest

from solver.io import write_motion
from solver.io.heading import headings, run_headings
from solver.motion import Motion
from test_measures_by_runs import comings_and_goings, long_and_sparse


def dense_headings(P, fps, min_speed=0.05):
    """The walking direction on the dense array (as solver.io.heading documents it)."""
    F, N = P.shape[:2]
    pad = np.full((1, N, 2), np.nan)
    nxt, prv = np.concatenate([P[1:], pad]), np.concatenate([pad, P[:-1]])
    d = (nxt - prv) / 2
    d = np.where(np.isnan(d), nxt - P, d)
    d = np.where(np.isnan(d), P - prv, d)
    moving = np.hypot(d[..., 0], d[..., 1]) * fps >= min_speed
    angle = np.arctan2(d[..., 1], d[..., 0])
    last = np.maximum.accumulate(np.where(moving, np.arange(F)[:, None], -1), axis=0)
    first = np.where(moving.any(axis=0), np.argmax(moving, axis=0), -1)
    src = np.where(last >= 0, last, first[None, :])
    out = np.where(src >= 0, angle[np.maximum(src, 0), np.arange(N)[None, :]], 0.0)
    out[np.isnan(P[..., 0])] = np.nan
    return out


def random_motion(rng):
    F, N = int(rng.integers(1, 14)), int(rng.integers(1, 6))
    still = rng.random((F, N, 1)) < 0.4                        # standing for a while
    P = np.cumsum(rng.normal(0, 0.05, (F, N, 2)) * ~still, axis=0)
    P[rng.random((F, N)) < 0.3] = np.nan                       # gaps, late entries, early exits
    return P


def test_headings_equal_the_dense_rule_on_random_presence():
    rng = np.random.default_rng(0)
    for _ in range(400):
        P = random_motion(rng)
        want = dense_headings(P, 10.0)
        np.testing.assert_array_equal(headings(P, 10.0), want)
        m = Motion(P, list(range(P.shape[1])), 10.0)
        n, f = m.run_index()
        got = np.full(P.shape[:2], np.nan)
        got[f, n] = run_headings(m.offsets, m.xy, 10.0)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("seed", range(3))
def test_jupedsim_rows_equal_the_dense_rows(tmp_path, seed):
    m = comings_and_goings(seed).with_(ids=list(range(100, 109)))
    out = write_motion(m, tmp_path / "t.sqlite")
    with sqlite3.connect(out) as con:
        rows = con.execute("SELECT frame, id, pos_x, pos_y, ori_x, ori_y FROM trajectory_data "
                           "ORDER BY rowid").fetchall()
        frames = [r[0] for r in con.execute("SELECT frame FROM frame_data ORDER BY rowid")]
    P = m.positions
    h = dense_headings(P, m.fps)
    f, n = np.nonzero(~np.isnan(P[..., 0]))
    want = list(zip(f.tolist(), (np.asarray(m.ids)[n]).tolist(), P[f, n, 0].tolist(),
                    P[f, n, 1].tolist(), np.cos(h[f, n]).tolist(), np.sin(h[f, n]).tolist()))
    assert rows == want and frames == list(range(m.n_frames))


def test_pedpy_trajectory_data_equals_the_dense_rows():
    pytest.importorskip("pedpy")
    from solver.io.pedpy_data import trajectory_data
    m = comings_and_goings(1).with_(ids=list(range(1, 10)))
    df = trajectory_data(m).data
    P = m.positions
    f, n = np.nonzero(~np.isnan(P[..., 0]))
    assert df["frame"].tolist() == f.tolist() and df["id"].tolist() == (n + 1).tolist()
    assert df["x"].tolist() == P[f, n, 0].tolist() and df["y"].tolist() == P[f, n, 1].tolist()


@pytest.mark.parametrize("seed", range(3))
def test_paraview_frames_equal_the_dense_frames(seed):
    pytest.importorskip("vtkmodules")
    from vtkmodules.util.numpy_support import vtk_to_numpy

    from stviz.vtk_export import motion_frames
    m = comings_and_goings(seed)
    P = m.positions
    vel = np.zeros(P.shape[:2] + (3,))
    vel[:-1, :, :2] = np.nan_to_num((P[1:] - P[:-1]) * m.fps)
    vel[-1] = vel[-2]
    group = np.arange(m.n_agents) * 7
    for f, mesh in enumerate(motion_frames(m, {"group": group})):
        idx = np.nonzero(~np.isnan(P[f, :, 0]))[0]
        pd = mesh.GetPointData()
        np.testing.assert_array_equal(vtk_to_numpy(mesh.GetPoints().GetData())[:, :2], P[f, idx])
        np.testing.assert_array_equal(vtk_to_numpy(pd.GetArray("agent_index")), idx)
        np.testing.assert_array_equal(vtk_to_numpy(pd.GetArray("velocity")), vel[f, idx])
        np.testing.assert_array_equal(vtk_to_numpy(pd.GetArray("group")), group[idx])
    assert f == m.n_frames - 1


def test_writers_memory_follows_the_samples(tmp_path):
    m = long_and_sparse()
    dense_bytes = m.n_frames * m.n_agents * 16            # one dense copy: 256 MB
    for name, run in (("headings", lambda: run_headings(m.offsets, m.xy, m.fps)),
                      ("sqlite", lambda: write_motion(m, tmp_path / "a.sqlite")),
                      ("csv", lambda: write_motion(m, tmp_path / "a.csv"))):
        tracemalloc.start()
        run()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < dense_bytes / 20, (name, peak)
    assert "positions" not in m._cache


@pytest.mark.parametrize("seed", range(3))
def test_usd_parked_track_equals_the_dense_parked_table(seed):
    from solver.io.usd import _Parked, local_origin, parked_positions
    m = comings_and_goings(seed)
    origin = local_origin(m)
    want = parked_positions(m.positions - origin)
    pos, h, present = _Parked(m, origin).frames(0, m.n_frames)
    np.testing.assert_array_equal(pos, want)
    np.testing.assert_array_equal(h, headings(want, m.fps))
    np.testing.assert_array_equal(present, ~np.isnan(m.positions[..., 0]))
    for lo, hi in ((0, 1), (3, 17), (m.n_frames - 1, m.n_frames)):
        part = _Parked(m, origin).frames(lo, hi)
        np.testing.assert_array_equal(part[0], want[lo:hi])


def test_usd_written_in_blocks_of_frames_is_the_same_file(tmp_path, monkeypatch):
    pytest.importorskip("pxr")
    import solver.io.usd as U
    m = comings_and_goings(2)
    U.write_usd(m, tmp_path / "whole.usda", agents={"group": np.arange(m.n_agents)})
    for cells in (1, 2 * m.n_agents, 5 * m.n_agents + 3):       # one frame, two, five at a time
        monkeypatch.setattr(U, "FRAME_BLOCK_CELLS", cells)
        U.write_usd(m, tmp_path / "parts.usda", agents={"group": np.arange(m.n_agents)})
        assert (tmp_path / "parts.usda").read_text() == (tmp_path / "whole.usda").read_text()


def test_usd_numbers_follow_the_samples_and_a_block_of_frames(tmp_path, monkeypatch):
    pytest.importorskip("pxr")
    import solver.io.usd as U
    m = long_and_sparse(frames=6_000, people=300)          # the stage itself keeps F x N samples
    monkeypatch.setattr(U, "FRAME_BLOCK_CELLS", 3_000)
    tracemalloc.start()
    U.write_usd(m, tmp_path / "a.usdc")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < m.n_frames * m.n_agents * 16 / 10, peak   # numpy's share: no (F, N) table
