"""solver.io.rows: parsed rows -> Motion with the stride lattice (frame0, offset,
snapping), duplicates / order / gaps / bounds named by line, and the number and
id rules both reading paths share."""
import warnings

import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.rows import (Lines, MixedIds, RowCollector, SnapWarning, _Rows, _snap, as_num,
                            codes_of, fill_run_gaps, fmt_num, int_key, is_number, motion_from_rows,
                            parse_number)


def rows(data, lines=None):
    """data: (frame, id, x, y) tuples -> (_Rows, ids, codes)."""
    ids, codes = codes_of([d[1] for d in data])
    lines = list(range(2, 2 + len(data))) if lines is None else lines
    return _Rows(lines, [d[0] for d in data], ids, [(d[2], d[3]) for d in data], codes), ids, codes


def motion(data, **kw):
    r, ids, codes = rows(data)
    return motion_from_rows(r, ids, codes, 2.5, "f.txt", "test", **kw)


def test_stride_frame0_and_offset():
    m = motion([(105, 1, 0, 0), (115, 1, 1, 0), (115, 2, 5, 5), (125, 1, 2, 0), (125, 2, 6, 5)])
    assert m.meta["stride"] == 10 and m.frame0 == 11 and m.meta["frame_offset"] == -5
    assert m.ids == [1, 2] and m.n_frames == 3
    # row i is file frame (frame0 + i) * stride + offset
    assert [(m.frame0 + i) * 10 + m.meta["frame_offset"] for i in range(3)] == [105, 115, 125]
    assert np.array_equal(m.positions[:, 1], [[np.nan, np.nan], [5, 5], [6, 5]], equal_nan=True)


def test_rows_off_the_lattice_snap_with_a_warning_naming_the_line():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        m = motion([(0, 1, 0, 0), (10, 1, 1, 0), (20, 1, 2, 0), (30.4, 1, 3, 0), (40, 1, 4, 0), (50, 1, 5, 0)])
    assert m.n_frames == 6 and m.meta["stride"] == 10 and m.meta["snap"]["rows_moved"] == 1
    assert np.isclose(m.meta["snap"]["max_shift"], 0.4)
    (warn,) = [x for x in w if x.category is SnapWarning]
    assert "first at line 5" in str(warn.message)


@pytest.mark.parametrize("data, msg", [
    ([(0, 1, 0, 0), (0, 1, 1, 1)], r"duplicate rows for individual 1 at frame 0 \(lines 2 and 3\)"),
    ([(0, 1, 0, 0), (10, 1, 0, 0), (20, 1, 0, 0), (11, 1, 0, 0)], r"frames not in increasing order at line 5"),
    ([(0, 1, 0, 0), (1, 1, np.inf, 0)], r"line 3: individual 1 frame 1: infinite position"),
    ([(0, 1, 0, 0), (1, 1, 2e8, 0)], r"line 3: individual 1 frame 1: position \(200000000, 0\) beyond"),
    ([(0, 1, 0, 0), (1, 1, 0, 0), (3, 1, 0, 0)], r"individual 1 is missing at frames 2\.\.2"),
    ([(0, 1, 0, 0), (10, 1, 0, 0), (20, 1, 0, 0), (30, 1, 0, 0), (30, 2, 0, 0), (30.3, 2, 0, 0), (40, 1, 0, 0)],
     r"individual 2: frames 30 \(line 6\) and 30\.3 \(line 7\) snap to the same frame"),
])
def test_bad_rows_are_named(data, msg):
    with pytest.raises(StvizError, match=r"f\.txt: .*" + msg):
        motion(data)


def test_gaps_are_filled_linearly_when_asked():
    m = motion([(0, 1, 0, 0), (1, 1, 1, 2), (4, 1, 4, 8)], interpolate=True)
    assert m.meta["interpolated"] == 2
    assert np.allclose(m.positions[:, 0], [[0, 0], [1, 2], [2, 4], [3, 6], [4, 8]])
    xy = np.zeros((3, 2))
    assert fill_run_gaps(np.array([0]), np.array([0, 3]), xy, np.array([3]), [1], False, str,
                         "x") == 0                       # present throughout: no gap


def test_lines_runs_and_arrays():
    L = Lines()
    L.append(10, 3)
    L.append(None, 2, np.array([50, 70]))
    L.append(100, 2)
    assert len(L) == 7 and [L[r] for r in range(7)] == [10, 11, 12, 50, 70, 100, 101]
    assert L[-1] == 101 and L.array().tolist() == [10, 11, 12, 50, 70, 100, 101]
    with pytest.raises(IndexError):
        L[7]
    assert Lines.of([3, 4])[1] == 4


def test_row_collector_keeps_first_appearance_refuses_mixed_ids_and_too_many_rows():
    c = RowCollector("f")
    c.add(2, [0, 0], [[0, 0], [1, 1]], [7, 3])
    c.add(4, [1], [[2, 2]], [7])
    r = c.rows()
    assert r.agents == [7, 3] and r.codes.tolist() == [0, 1, 0] and r.lines[2] == 4
    with pytest.raises(MixedIds):
        c2 = RowCollector("f")
        c2.add(2, [0], [[0, 0]], [1])
        c2.add(3, [0], [[0, 0]], ["a"])
    c3 = RowCollector("f.csv", max_rows=2)
    with pytest.raises(StvizError, match=r"f\.csv.*2.*line 4"):
        c3.add(2, [0, 1, 2], np.zeros((3, 2)), [1, 1, 1])


def test_numbers_and_ids():
    for ok in ("1", " -2.5 ", "1e3", ".5", "5.", "nan", "Infinity", "\t+3E-2"):
        assert is_number(ok), ok
    for bad in ("1_000", "١", "1,5", "", "0x10", "1e", "\u20031"):
        assert not is_number(bad), bad
    with pytest.raises(StvizError, match=r"f: line 3: unparsable x '1_0'"):
        parse_number("1_0", "x", "f", 3)
    assert int_key(" 42 ", "f", 1) == 42
    with pytest.raises(StvizError, match=r"f: line 9: individual id '9{24}\.\.\.' \(30 characters\) is an integer beyond the 64-bit"):
        int_key("9" * 30, "f", 9)
    assert as_num(3.0) == 3 and isinstance(as_num(3.0), int) and as_num(2.5) == 2.5
    assert fmt_num(10.0) == "10" and fmt_num(0.1) == "0.1"


def test_snap_lattice():
    stride, offset, k, shift = _snap(np.array([3.0, 13, 23.2, 33, 43]))
    assert stride == 10 and offset == 3 and k.tolist() == [0, 1, 2, 3, 4]
    assert np.allclose(shift, [0, 0, 0.2, 0, 0])
