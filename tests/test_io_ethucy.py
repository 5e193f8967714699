"""solver.io.ethucy: the whitespace layout `frame person x y [...]` read exactly
(floats for ids and frames, the 2.5 fps default and the stride), the fast and the
line-by-line parsers agreeing, and a malformed line named."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import read_motion
from solver.io.csv import FAST_BYTES
from solver.io.ethucy import ETHUCY_FPS, ethucy_ids, parse_ethucy


def read(tmp_path, text, name="obsmat.txt", **kw):
    p = tmp_path / name
    p.write_text(text)
    return read_motion(p, format="ethucy", **kw)


def test_small_file_reads_exactly_with_the_default_fps_and_stride(tmp_path):
    m = read(tmp_path, "0.0 1.0 1.25 2\n10.0 1.0 2.5 2 9 9\n10 2 -1 0.1\n20 2 -1 0.2\n")
    assert m.fps == ETHUCY_FPS == 2.5 and m.meta["stride"] == 10 and m.frame0 == 0
    assert m.ids == [1, 2] and m.n_frames == 3
    assert np.array_equal(m.present, [[True, False], [True, True], [False, True]])
    assert np.array_equal(m.positions[1], [[2.5, 2], [-1, 0.1]])
    assert read(tmp_path, "0 1 0 0\n10 1 1 0\n", fps=25).fps == 25


def test_ids_written_as_floats_are_one_individual_names_stay_names():
    assert ethucy_ids(["3", "3.0", "4.0"])[0] == [3, 4]
    assert ethucy_ids(["3", "3.0", "4.0"])[1].tolist() == [0, 0, 1]
    assert ethucy_ids(["3", "a"])[0] == ["3", "a"]
    r = parse_ethucy("0 p 1 2\n1 q 3 4\n", "mem")
    assert list(r.agents) == ["p", "q"]


def test_fast_and_slow_parsers_agree_on_a_large_file(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    n = FAST_BYTES // 20 + 100
    for k in range(n):
        rows.append(f"{(k // 4) * 10} {k % 4} {rng.standard_normal()!r} {rng.standard_normal()!r}")
    text = "\n".join(rows) + "\n"
    big = read(tmp_path, text, name="big.txt")
    # the same rows in memory, line by line
    r = parse_ethucy(text, "mem")
    assert big.n_individuals == 4 and big.n_frames == n // 4 + (n % 4 > 0)
    xy = np.array([[float(v) for v in line.split()[2:]] for line in rows])
    got = big.positions[np.arange(n) // 4, np.arange(n) % 4]
    assert np.array_equal(got, xy) and len(r.xy) == n


def test_a_bad_line_deep_in_a_large_file_is_named(tmp_path):
    rows = [f"{(k // 2) * 10} {k % 2} 1.0 2.0" for k in range(FAST_BYTES // 10)]
    rows[5001] = "25000 1 1.0 oops"
    with pytest.raises(StvizError, match=r"big\.txt: line 5002: unparsable y 'oops' \(individual 1, frame 25000\)"):
        read(tmp_path, "\n".join(rows) + "\n", name="big.txt")


@pytest.mark.parametrize("text, msg", [
    ("0 1 1.5 2\n10 1 2 3\n20 1 x 3\n", r"line 3: unparsable x 'x' \(individual 1, frame 20\)"),
    ("0 1 1.5\n", r"line 1: 3 columns, need at least 4"),
    ("0 1 1 2\n10 1 2 3\n10 1 2 3\n", r"duplicate rows for individual 1 at frame 10 \(lines 2 and 3\)"),
    ("", "empty file"),
])
def test_a_malformed_file_is_named(tmp_path, text, msg):
    with pytest.raises(StvizError, match=r"obsmat\.txt: " + msg):
        read(tmp_path, text)
