"""solver.io.pda: a small Pedestrian Dynamics Data Archive file read exactly
(ids, frames, fps, the walkable area); files that point elsewhere or lack
fields are refused by name."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.pda import HDF5_MAGIC, looks_like, read_pda, walkable_wkt

h5py = pytest.importorskip("h5py")
pytest.importorskip("pedpy")

DT = np.dtype([("id", "<i8"), ("frame", "<i8"), ("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
WKT = "POLYGON ((-5 -5, 15 -5, 15 15, -5 15, -5 -5))"


def pda(path, rows, fps=16.0, wkt=WKT, fields=DT):
    with h5py.File(path, "w") as f:
        ds = f.create_dataset("trajectory", data=np.array(rows, dtype=fields))
        if fps is not None:
            ds.attrs["fps"] = fps
        if wkt is not None:
            f.attrs["wkt_geometry"] = wkt
    return path


ROWS = [(3, 10, 0.5, 1.0, 0), (3, 11, 0.75, 1.0, 0), (8, 11, 2.0, -1.0, 0), (3, 12, 1.0, 1.0, 0),
        (8, 12, 2.125, -1.0, 0)]


def test_a_small_file_reads_exactly(tmp_path):
    p = pda(tmp_path / "t.h5", ROWS)
    m = read_pda(p)
    assert m.ids == [3, 8] and m.fps == 16.0 and m.frame0 == 10 and m.n_frames == 3
    want = np.array([[[0.5, 1], [np.nan, np.nan]], [[0.75, 1], [2, -1]], [[1, 1], [2.125, -1]]])
    assert np.array_equal(m.positions, want, equal_nan=True)
    assert m.meta["walkable_wkt"] == WKT and walkable_wkt(p) == WKT
    assert looks_like(p.read_bytes()[:8], str(p)) and p.read_bytes()[:8] == HDF5_MAGIC


def test_without_a_walkable_area_meta_says_none(tmp_path):
    m = read_pda(pda(tmp_path / "t.h5", ROWS, wkt=None))
    assert m.meta["walkable_wkt"] is None


def test_missing_pieces_are_named(tmp_path):
    nofield = np.dtype([("id", "<i8"), ("frame", "<i8"), ("x", "<f8")])
    p = pda(tmp_path / "f.h5", [(1, 0, 0.0)], fields=nofield)
    with pytest.raises(StvizError, match=r"f\.h5: .*does not contain the fields 'y'"):
        read_pda(p)
    with h5py.File(tmp_path / "e.h5", "w") as f:
        f.create_group("other")
    with pytest.raises(StvizError, match=r"e\.h5: .*does not contain a 'trajectory' dataset"):
        read_pda(tmp_path / "e.h5")
    with pytest.raises(StvizError, match="fps"):
        read_pda(pda(tmp_path / "n.h5", ROWS, fps=None))


def test_a_link_to_another_file_is_refused(tmp_path):
    target = pda(tmp_path / "target.h5", ROWS)
    with h5py.File(tmp_path / "link.h5", "w") as f:
        f["trajectory"] = h5py.ExternalLink(str(target), "/trajectory")
    with pytest.raises(StvizError, match=r"link\.h5"):
        read_pda(tmp_path / "link.h5")


def test_fps_given_must_agree(tmp_path):
    p = pda(tmp_path / "t.h5", ROWS)
    assert read_pda(p, fps=16).fps == 16
    with pytest.raises(StvizError, match="16"):
        read_pda(p, fps=25)
