"""solver/io/crowdit.py: crowd:it CSV (pedID, time, posX, posY) is recognised
by its header and read with the frame rate of its time steps."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import read_motion
from solver.io.crowdit import looks_like, read_crowdit


def _write(path, rows, header="pedID,time,posX,posY,extra"):
    path.write_text(header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n", "utf-8")
    return path


def _rows(fps=4.0, n=2, frames=9):
    return [(p, round(f / fps, 6), 0.5 * f + p, 2.0 * p, 7) for f in range(frames) for p in range(1, n + 1)]


def test_positions_ids_and_rate_are_read(tmp_path):
    m = read_crowdit(_write(tmp_path / "a.csv", _rows()))
    assert m.fps == pytest.approx(4.0) and sorted(map(str, m.ids)) == ["1", "2"]
    P = np.asarray(m.positions)
    k = [str(i) for i in m.ids].index("2")
    assert P.shape == (9, 2, 2)
    assert np.allclose(P[:, k, 0], 0.5 * np.arange(9) + 2) and np.allclose(P[:, k, 1], 4.0)


def test_the_header_is_what_is_recognised(tmp_path):
    assert looks_like("\ufeffpedID, time ,posX,posY\n1,0,0,0", "x.csv")
    assert not looks_like("id,frame,x,y\n", "x.csv")
    assert not looks_like("", "x.csv")
    f = _write(tmp_path / "b.csv", _rows())
    m = read_motion(f)                                          # detected, no fps needed
    assert m.fps == pytest.approx(4.0)


def test_a_given_fps_must_agree(tmp_path):
    f = _write(tmp_path / "c.csv", _rows(fps=4.0))
    assert read_crowdit(f, fps=4.0).fps == pytest.approx(4.0)
    with pytest.raises(StvizError) as e:
        read_crowdit(f, fps=25.0)
    assert "c.csv" in str(e.value)


def test_unparsable_numbers_are_refused_naming_the_file(tmp_path):
    rows = _rows()
    rows[3] = (2, 0.25, "abc", 1.0, 7)
    with pytest.raises(StvizError) as e:
        read_crowdit(_write(tmp_path / "d.csv", rows))
    assert "d.csv" in str(e.value)
