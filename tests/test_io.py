"""Tests for solver.io: reading CSV / ETH-UCY files, snapping, validation, writing."""
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import (SnapWarning, atomic_write_bytes, atomic_write_text, read_motion,
                       write_csv)
from solver.motion import Motion

ETHUCY = Path("/work/shared/data/ethucy")
ZARA01 = ETHUCY / "crowds_zara01.txt"
STUDENTS003 = ETHUCY / "students003.txt"


def put(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def csv_text(rows, header="frame,agent,x,y"):
    return header + "\n" + "".join(",".join(str(v) for v in r) + "\n" for r in rows)


def by_frame(rows):
    return sorted(rows, key=lambda r: r[0])


def same_bits(a, b):
    """Positions equal bit for bit (NaN pattern included, -0.0 distinguished)."""
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


# ---------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------

def test_csv_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(7)
    F, N = 12, 4
    pos = rng.normal(scale=30.0, size=(F, N, 2))
    pos[0, 0] = (0.1 + 0.2, -0.0)            # awkward floats: need 17 digits / sign of zero
    pos[1, 0] = (1e-300, 99999999.99999999)  # tiny; the largest float below the 1e8 m bound
    pos[:3, 3] = np.nan                      # the last individual enters late
    pos[9:, 2] = np.nan                      # another leaves early
    m = Motion(pos, [10, 3, 7, 42], fps=12.5, frame0=100, source=None)

    out = write_csv(m, tmp_path / "out.csv")
    back = read_motion(out, fps=12.5)

    assert same_bits(back.positions, m.positions)
    assert back.ids == [10, 3, 7, 42] and all(type(a) is int for a in back.ids)
    assert back.frame0 == 100 and back.fps == 12.5
    lines = out.read_text().splitlines()
    assert lines[0] == "frame,agent,x,y"
    assert len(lines) - 1 == int(m.present.sum())
    assert lines[1] == "100,10,0.30000000000000004,-0.0"
    frames = [int(ln.split(",")[0]) for ln in lines[1:]]
    assert frames == sorted(frames) and frames[0] == 100 and frames[-1] == 111


def test_csv_round_trip_of_reordered_ids_is_exact_up_to_order(tmp_path):
    # the reader orders ids by first appearance; an N order that differs from it
    # (here: the first individual enters late) comes back permuted, data intact
    pos = np.arange(3 * 2 * 2, dtype=float).reshape(3, 2, 2) / 7
    pos[0, 0] = np.nan
    m = Motion(pos, ["late", "early"], fps=4)
    back = read_motion(write_csv(m, tmp_path / "perm.csv"), fps=4)
    assert back.ids == ["early", "late"]
    assert same_bits(back.select(m.ids).positions, m.positions)


def test_csv_string_ids_kept_as_strings(tmp_path):
    p = put(tmp_path, "names.csv", csv_text(
        [(0, "bob", 1, 2), (0, "7", 3, 4), (1, "bob", 1.5, 2), (1, "7", 3, 4.5), (1, "a,b", 0, 0)]
    ).replace("1,a,b,0,0", '1,"a,b",0,0'))
    m = read_motion(p, fps=10)
    assert m.ids == ["bob", "7", "a,b"]
    assert m.positions[1, 0].tolist() == [1.5, 2.0]
    assert np.isnan(m.positions[0, 2]).all()
    # ids with commas survive a round trip through write_csv
    back = read_motion(write_csv(m, tmp_path / "names_out.csv"), fps=10)
    assert back.ids == ["bob", "7", "a,b"] and same_bits(back.positions, m.positions)


def test_csv_int_ids_are_ints_in_order_of_first_appearance(tmp_path):
    p = put(tmp_path, "ints.csv", csv_text([(5, 3, 0, 0), (5, 1, 1, 1), (6, 3, 0, 1), (6, 2, 2, 2)]))
    m = read_motion(p, fps=10)
    assert m.ids == [3, 1, 2] and all(type(a) is int for a in m.ids)
    assert m.frame0 == 5 and m.n_frames == 2
    assert m.positions[1, m.index_of(2)].tolist() == [2.0, 2.0]


def test_csv_header_any_order_extra_columns_and_whitespace(tmp_path):
    p = put(tmp_path, "cols.csv",
            " y , x,agent , speed, frame\n2.5, 1.25, 4, 99, 0\n3.5, 1.75, 4, 99, 1\n")
    m = read_motion(p, fps=5)
    assert m.ids == [4]
    assert m.positions[:, 0].tolist() == [[1.25, 2.5], [1.75, 3.5]]
    assert m.source == str(p) and m.fps == 5.0


# ---------------------------------------------------------------------------
# ETH/UCY
# ---------------------------------------------------------------------------

def test_ethucy_zara01():
    m = read_motion(ZARA01)
    assert m.n_agents == 148
    assert m.fps == 2.5
    assert m.meta["stride"] == 10 and m.frame0 == 0
    assert m.n_frames == 901                                   # frames 0..9000 step 10
    assert m.ids[:3] == [1, 2, 3] and all(type(a) is int for a in m.ids)
    assert m.positions[0, m.index_of(1)].tolist() == [13.449, 3.938]   # first row of the file
    assert m.positions[900, m.index_of(148)].tolist() == [0.503, 6.190]  # last row
    assert int(m.present.sum()) == 5005                        # every row landed in its own cell
    assert m.meta["snap"]["rows_moved"] == 0


def test_ethucy_students003_four_columns():
    m = read_motion(STUDENTS003)
    assert m.n_agents == 434
    assert all(type(a) is int for a in m.ids)                  # "1.0" -> 1
    assert m.n_frames == 541 and m.meta["stride"] == 10
    assert int(m.present.sum()) == 17953
    assert m.positions[0, m.index_of(1)].tolist() == [9.0499997139, 6.03809293275]
    assert m.positions[540, m.index_of(408)].tolist() == [13.4878670155, 11.1284678008]


def test_phase_shift_snaps_and_reports(tmp_path):
    # agent 1 on the 780 + 6k lattice, agent 2 later on 4163 + 6k (one frame off)
    rows = [f"{780 + 6 * i} 1 {float(i)} 0.0" for i in range(8)]
    rows += [f"{4163 + 6 * i} 2 {float(i)} 1.0" for i in range(5)]
    p = put(tmp_path, "shifted.txt", "\n".join(rows) + "\n")
    with pytest.warns(SnapWarning, match="shifted.txt"):
        m = read_motion(p)
    assert m.meta["snap"] == {"stride": 6, "max_shift": 1, "rows_moved": 5}
    assert m.meta["stride"] == 6 and m.frame0 == 130
    k = (4164 - 780) // 6                                       # 4163 -> 4164 on the lattice
    assert m.n_frames == k + 5
    assert m.positions[k, m.index_of(2)].tolist() == [0.0, 1.0]
    assert m.positions[k + 4, m.index_of(2)].tolist() == [4.0, 1.0]
    assert m.positions[7, m.index_of(1)].tolist() == [7.0, 0.0]
    assert int(m.present.sum()) == 13


def test_no_warning_when_nothing_moves(tmp_path):
    p = put(tmp_path, "clean.txt", "0 1 0 0\n10 1 1 0\n20 1 2 0\n20 2 1 1\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = read_motion(p)
    assert m.meta["snap"]["rows_moved"] == 0 and m.n_frames == 3


def test_missing_frame_number_is_a_gap_not_a_new_stride(tmp_path):
    # frames 0,10,20, (30 missing for everyone), 40, 50: still stride 10
    rows = [f"{f} 1 {f / 10} 0" for f in (0, 10, 20, 40, 50)]
    rows += [f"{f} 2 0 {f / 10}" for f in (40, 50)]
    p = put(tmp_path, "hole.txt", "\n".join(sorted(rows, key=lambda r: int(r.split()[0]))))
    with pytest.raises(StvizError, match=r"individual 1 .*frames 30\.\.30"):
        read_motion(p)
    m = read_motion(p, interpolate=True)
    assert m.meta["stride"] == 10 and m.n_frames == 6
    assert m.positions[3, 0].tolist() == [3.0, 0.0]
    assert np.isnan(m.positions[:4, 1]).all()


def test_snap_collision_is_a_duplicate(tmp_path):
    rows = [f"{6 * i} 1 0 0" for i in range(11)] + ["12 2 0 0", "13 2 1 1"]
    p = put(tmp_path, "collide.txt", "\n".join(sorted(rows, key=lambda r: int(r.split()[0]))))
    with pytest.raises(StvizError) as e:
        read_motion(p)
    msg = str(e.value)
    assert "collide.txt" in msg and "individual 2" in msg and "12" in msg and "13" in msg


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------

BAD = [
    # (file name, content, read_motion kwargs, substrings the message must contain)
    ("empty.csv", "", {"fps": 10}, ["empty.csv", "empty"]),
    ("blank.txt", "\n  \n\t\n", {}, ["blank.txt", "empty"]),
    ("header_only.csv", "frame,agent,x,y\n", {"fps": 10}, ["header_only.csv", "no data rows"]),
    ("no_y.csv", "frame,agent,x\n0,1,2\n", {"fps": 10}, ["no_y.csv", "lacks", "y", "line 1"]),
    ("short_row.csv", "frame,agent,x,y\n0,1,2,3\n1,1,2\n", {"fps": 10},
     ["short_row.csv", "line 3", "missing columns", "y"]),
    ("three_cols.txt", "0 1 2.0 3.0\n10 1 2.0\n", {}, ["three_cols.txt", "line 2", "at least 4"]),
    ("nan.csv", csv_text([(0, 7, 1.0, 1.0), (1, 7, "nan", 1.0)]), {"fps": 10},
     ["nan.csv", "line 3", "individual 7", "frame 1", "NaN"]),
    ("inf.txt", "0 9 1 2\n4 9 inf 2\n", {}, ["inf.txt", "line 2", "individual 9", "frame 4", "infinite"]),
    ("garbage.csv", csv_text([(0, 5, 1.0, "abc")]), {"fps": 10},
     ["garbage.csv", "line 2", "'abc'", "individual 5", "frame 0"]),
    ("dup.csv", csv_text([(0, 5, 1, 1), (1, 5, 2, 2), (2, 5, 3, 3), (2, 5, 3, 4)]), {"fps": 10},
     ["dup.csv", "duplicate", "individual 5", "frame 2", "lines 4 and 5"]),
    ("decreasing.csv", csv_text([(0, 1, 0, 0), (1, 1, 0, 0), (2, 1, 0, 0), (1, 2, 0, 0)]),
     {"fps": 10}, ["decreasing.csv", "not in increasing order", "line 5", "frame 1 after 2"]),
    ("gap.csv", csv_text(by_frame([(f, 1, f, 0) for f in range(8)] + [(f, 2, 0, f) for f in (3, 4, 7)])),
     {"fps": 10}, ["gap.csv", "individual 2", "5..6", "interpolate=True"]),
    ("nofps.csv", csv_text([(0, 1, 0, 0)]), {}, ["nofps.csv", "pass fps"]),
    ("zero_fps.txt", "0 1 0 0\n", {"fps": 0}, ["zero_fps.txt", "fps"]),
    ("neg_fps.csv", csv_text([(0, 1, 0, 0)]), {"fps": -2.5}, ["neg_fps.csv", "fps", "-2.5"]),
    ("headerless.csv", "0,1,2,3\n", {"fps": 10}, ["headerless.csv", "no CSV header"]),
]


@pytest.mark.parametrize("name,content,kwargs,parts", BAD, ids=[b[0] for b in BAD])
def test_bad_input_raises_naming_the_cause(tmp_path, name, content, kwargs, parts):
    p = put(tmp_path, name, content)
    with pytest.raises(StvizError) as e:
        read_motion(p, **kwargs)
    msg = str(e.value)
    for part in parts:
        assert part in msg, f"{part!r} not in {msg!r}"


def test_gap_error_reports_source_frame_numbers(tmp_path):
    rows = [(f, 1, 0, 0) for f in range(100, 160, 10)] + [(f, 2, 0, 0) for f in (100, 110, 150)]
    rows.sort(key=lambda r: r[0])
    p = put(tmp_path, "gap10.csv", csv_text(rows))
    with pytest.raises(StvizError, match=r"individual 2 is missing at frames 120\.\.140"):
        read_motion(p, fps=2.5)


def test_missing_file_is_a_stviz_error(tmp_path):
    with pytest.raises(StvizError, match="nowhere.csv"):
        read_motion(tmp_path / "nowhere.csv", fps=10)


def test_unknown_format_rejected(tmp_path):
    p = put(tmp_path, "a.txt", "0 1 0 0\n")
    with pytest.raises(StvizError, match="format"):
        read_motion(p, format="json")


def test_explicit_format_overrides_extension(tmp_path):
    p = put(tmp_path, "looks.csv", "0 1 0.5 0.25\n10 1 1.5 0.25\n")
    m = read_motion(p, format="ethucy")
    assert m.fps == 2.5 and m.positions[:, 0, 0].tolist() == [0.5, 1.5]


# ---------------------------------------------------------------------------
# interpolation
# ---------------------------------------------------------------------------

def test_interpolate_fills_gap_linearly(tmp_path):
    rows = [(f, 1, 0, 0) for f in range(9)]
    rows += [(3, 2, 0.0, 0.0), (4, 2, 1.0, 2.0), (7, 2, 4.0, 8.0), (8, 2, 5.0, 10.0)]
    rows.sort(key=lambda r: r[0])
    p = put(tmp_path, "interp.csv", csv_text(rows))
    m = read_motion(p, fps=10, interpolate=True)
    a = m.index_of(2)
    assert m.positions[5, a].tolist() == [2.0, 4.0]
    assert m.positions[6, a].tolist() == [3.0, 6.0]
    assert m.meta["interpolated"] == 2
    assert np.isnan(m.positions[:3, a]).all()                  # no extrapolation before entry
    assert int(m.present.sum()) == 9 + 6


# ---------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------

def test_write_csv_refuses_to_overwrite_source(tmp_path):
    p = put(tmp_path, "orig.csv", csv_text([(0, 1, 0.5, 0.5), (1, 1, 1.5, 0.5)]))
    before = p.read_bytes()
    m = read_motion(p, fps=10)
    with pytest.raises(StvizError, match="orig.csv"):
        write_csv(m, p)
    with pytest.raises(StvizError, match="orig.csv"):            # same file via another spelling
        write_csv(m, tmp_path / "." / "orig.csv")
    assert p.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["orig.csv"]         # no temp file left behind


def test_write_csv_source_frame_numbers_round_trip(tmp_path):
    m = read_motion(ZARA01)
    out = write_csv(m, tmp_path / "zara_src.csv", frame_numbers="source")
    lines = out.read_text().splitlines()
    assert lines[1] == "0,1,13.449,3.938" and lines[-1] == "9000,148,0.503,6.19"
    back = read_motion(out, fps=2.5)
    assert same_bits(back.positions, m.positions) and back.ids == m.ids
    assert back.frame0 == m.frame0 and back.meta["stride"] == 10
    # index numbering: frame column is index + frame0, stride 1
    back_idx = read_motion(write_csv(m, tmp_path / "zara_idx.csv"), fps=2.5)
    assert same_bits(back_idx.positions, m.positions) and back_idx.meta["stride"] == 1


def test_atomic_write_text_and_bytes(tmp_path):
    target = tmp_path / "t.txt"
    atomic_write_text(target, "one\r\ntwo\n")
    assert target.read_bytes() == b"one\r\ntwo\n"               # newlines written verbatim
    os.chmod(target, 0o640)
    atomic_write_bytes(target, b"\x00\xffnew")
    assert target.read_bytes() == b"\x00\xffnew"
    assert (os.stat(target).st_mode & 0o777) == 0o640           # mode of the replaced file kept
    assert os.listdir(tmp_path) == ["t.txt"]


def test_atomic_write_failure_leaves_target_untouched(tmp_path):
    target = tmp_path / "keep.txt"
    target.write_text("old")
    with pytest.raises(StvizError, match="missing_dir"):
        atomic_write_text(tmp_path / "missing_dir" / "x.txt", "new")
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "not bytes")                   # fails inside the temp write
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["keep.txt"]
