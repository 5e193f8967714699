"""solver/io/viswalk.py: PTV Viswalk records ($VISION, * comments, a
$PEDESTRIAN: header, ';'-separated) read with the rate of their SIMSEC steps."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import read_motion
from solver.io.viswalk import looks_like, read_viswalk


def _write(path, fps=5.0, frames=6, first="$VISION"):
    lines = [first, "* a comment", "* another", "$PEDESTRIAN:NO;SIMSEC;COORDCENTX;COORDCENTY;SPEED"]
    for f in range(frames):
        for p in (3, 8):
            lines.append(f"{p};{f / fps:.4f};{0.2 * f + p:.4f};{-1.0 * p:.4f};1.0")
    path.write_text("\n".join(lines) + "\n", "utf-8")
    return path


def test_records_are_read_with_the_rate_of_their_times(tmp_path):
    m = read_viswalk(_write(tmp_path / "a.pp"))
    assert m.fps == pytest.approx(5.0)
    ids = [str(i) for i in m.ids]
    assert sorted(ids) == ["3", "8"]
    P = np.asarray(m.positions)
    k = ids.index("8")
    assert np.allclose(P[:, k, 0], 0.2 * np.arange(6) + 8) and np.allclose(P[:, k, 1], -8.0)


def test_recognised_by_its_first_line_and_detected(tmp_path):
    assert looks_like("\ufeff$VISION\n", "x") and not looks_like("* $VISION\n", "x")
    assert read_motion(_write(tmp_path / "b.pp")).fps == pytest.approx(5.0)


def test_a_disagreeing_fps_is_refused(tmp_path):
    with pytest.raises(StvizError) as e:
        read_viswalk(_write(tmp_path / "c.pp"), fps=30.0)
    assert "c.pp" in str(e.value)


def test_a_file_without_the_first_line_is_refused(tmp_path):
    with pytest.raises(StvizError) as e:
        read_viswalk(_write(tmp_path / "d.pp", first="$NOTVISION"))
    assert "d.pp" in str(e.value)
