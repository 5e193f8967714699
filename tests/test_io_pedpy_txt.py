"""solver/io/pedpy_txt.py: PedPy text (PeTrack) is written and read back to
the same motion (ids, frames, positions, rate); the frame rate and unit come
from the comment lines as PedPy takes them."""
import numpy as np
import pytest

from solver.dev.synth import marching_group
from solver.errors import StvizError
from solver.io.pedpy_txt import looks_like, read_pedpy_txt, write_pedpy_txt
from solver.motion import Motion


def test_write_then_read_is_the_same_motion(tmp_path):
    m = marching_group(4, 12, fps=8.0, path="s", jitter=0.1, seed=2)
    P = np.array(m.positions, float)
    P[:3, 2] = np.nan                                         # one who arrives late
    m = Motion(P, [3, 5, 7, 11], 8.0, frame0=40)
    out = write_pedpy_txt(m, tmp_path / "walk.txt")
    back = read_pedpy_txt(out)
    assert back.fps == pytest.approx(8.0) and back.frame0 == 40
    ids = [str(i) for i in back.ids]
    assert sorted(ids) == sorted(["3", "5", "7", "11"])      # (in order of first appearance)
    Q = np.asarray(back.positions)
    for k, i in enumerate(["3", "5", "7", "11"]):
        assert np.allclose(Q[:, ids.index(i)], P[:, k], equal_nan=True, atol=1e-6), i


def _text(rate_line="# framerate: 10 fps", unit_line="# id frame x/m y/m"):
    rows = [f"{i} {f} {0.5 * f + i} {2.0 * i}" for f in range(5) for i in (1, 2)]
    return "\n".join([rate_line, unit_line, *rows]) + "\n"


def test_rate_and_centimetres_from_the_comments(tmp_path):
    f = tmp_path / "cm.txt"
    f.write_text(_text("# framerate: 25.0", "# id frame x/cm y/cm"))
    m = read_pedpy_txt(f)
    assert m.fps == pytest.approx(25.0)
    P = np.asarray(m.positions)
    assert np.allclose(P[:, 0, 0], (0.5 * np.arange(5) + 1) / 100)   # centimetres -> metres


def test_no_rate_needs_an_fps_and_a_given_one_must_agree(tmp_path):
    f = tmp_path / "norate.txt"
    f.write_text(_text("# nothing here"))
    with pytest.raises(StvizError) as e:
        read_pedpy_txt(f)
    assert "norate.txt" in str(e.value)
    assert read_pedpy_txt(f, fps=10.0).fps == pytest.approx(10.0)
    g = tmp_path / "rate.txt"
    g.write_text(_text())
    with pytest.raises(StvizError):
        read_pedpy_txt(g, fps=12.0)


def test_recognised_by_its_layout(tmp_path):
    assert looks_like(_text(), "walk.txt")
    assert not looks_like("pedID,time,posX,posY\n1,0,0,0\n", "walk.csv")
