"""solver.io.table: a format's Layout read in bounded blocks: header, comments,
the fast and the line-by-line parsers agreeing, PedPy's frame rule from a time
column (measured), every bad row named by line."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.table import FAST_BYTES, Layout, frames_from_times, read_table, read_timed

L = Layout("Test", ";", ("pid", "t", "px", "py"), comment="#")


def write(tmp_path, text, name="a.txt"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_header_comments_and_rows(tmp_path):
    p = write(tmp_path, "# made by hand\npid;t;px;py\n1;0.0;0;0\n1;0.1;0.1;0\n2;0.1;5;5\n2;0.2;5;5.1\n1;0.2;0.2;0\n")
    rows, lead = read_table(p, "a.txt", L)
    assert lead == ["# made by hand"] and rows.agents == [1, 2]
    assert rows.codes.tolist() == [0, 0, 1, 1, 0] and rows.lines.array().tolist() == [3, 4, 5, 6, 7]
    m = read_timed(p, L, "test")
    assert m.fps == 10 and m.ids == [1, 2] and m.n_frames == 3
    assert np.array_equal(m.positions[:, 0], [[0, 0], [0.1, 0], [0.2, 0]])
    assert np.array_equal(m.positions[:, 1], [[np.nan, np.nan], [5, 5], [5, 5.1]], equal_nan=True)



def test_headerless_frame_layout(tmp_path):
    p = write(tmp_path, "1 0 0 0\n1 1 1 0\n2 1 3 3\n")
    rows, _ = read_table(p, "c", Layout("WS", None, None, second="frame"))
    assert rows.frames.tolist() == [0, 1, 1] and rows.agents == [1, 2]


def test_fast_and_slow_paths_agree(tmp_path):
    rng = np.random.default_rng(0)
    n = FAST_BYTES // 25 + 50
    xy = rng.standard_normal((n, 2))
    lines = [f"{k % 3};{(k // 3) / 10!r};{x!r};{y!r}" for k, (x, y) in enumerate(xy.tolist())]
    big = write(tmp_path, "pid;t;px;py\n" + "\n".join(lines) + "\n", "big.txt")
    rows, _ = read_table(big, "big", L)
    assert len(rows.frames) == n and np.array_equal(rows.xy, xy)
    assert rows.lines[n - 1] == n + 1
    lines[n - 7] = lines[n - 7].replace(";", ";;", 1)
    bad = write(tmp_path, "pid;t;px;py\n" + "\n".join(lines) + "\n", "bad.txt")
    with pytest.raises(StvizError, match=rf"bad: line {n - 7 + 2}"):
        read_table(bad, "bad", L)


@pytest.mark.parametrize("text, msg", [
    ("pid;t;px;py\n1;0.0;0;0\n1;0.1;x;0\n", r"line 3: unparsable px 'x' \(individual 1, t 0\.1\)"),
    ("a;b;c\n1;2;3\n", r"line 1: Missing columns: pid, t, px, py"),
    ("pid;t;px;py\n1;0.0;0;0\n1;0.0;1;0\n", r"line 3: individual 1: time 0 again \(also line 2\)"),
    ("pid;t;px;py\n1;0.5;0;0\n1;0.1;1;0\n", r"line 3: individual 1: time 0\.1 before 0\.5 of line 2"),
    ("pid;t;px;py\n1;0.0;0;0\n", "cannot determine the frame rate"),
    ("pid;t;px;py\n1.5;0;0;0\n", r"line 2: pid '1\.5' is not an integer"),
    ("pid;t;px;py\n", "no data rows"),
    ("", "no header line"),
])
def test_bad_rows_are_named(tmp_path, text, msg):
    with pytest.raises(StvizError, match=r"b\.txt: .*" + msg):
        read_timed(write(tmp_path, text, "b.txt"), L, "test")


def test_frames_from_times_is_pedpys_rule(tmp_path):
    # steps 0.1 and 0.15: mean 0.125 s, fps round(8) = 8, frame = round(t * 8)
    p = write(tmp_path, "pid;t;px;py\n1;0;0;0\n1;0.1;0;0\n1;0.25;0;0\n")
    rows, _ = read_table(p, "r", L)
    frames, fps = frames_from_times(rows, rows.agents, "r", "Test")
    assert fps == 8 and frames.tolist() == [0, 1, 2]
    with pytest.raises(StvizError, match="fps=25 given, but the file says 8"):
        frames_from_times(rows, rows.agents, "r", "Test", fps=25)
