"""solver.io.csv: write_csv -> read_motion round-trips exactly (positions bit for
bit, ids of every kind, frame0, source frame numbers); a malformed line is named."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import read_motion
from solver.io.csv import CSV_COLUMNS, csv_ids, is_csv_name, parse_csv, write_csv
from solver.motion import Motion


def motion(ids, F=5, frame0=0, seed=0):
    P = np.random.default_rng(seed).standard_normal((F, len(ids), 2)) * 100
    return Motion(P, ids, 25.0, frame0=frame0)


@pytest.mark.parametrize("ids", [
    [3, 1, 200],
    ["alice", "bob"],
    ["a,b", 'say "hi"', " pad ", "007", "line\nbreak"],
])
def test_round_trip_is_exact(tmp_path, ids):
    m = motion(ids, frame0=12)
    p = write_csv(m, tmp_path / "m.csv")
    assert p.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    back = read_motion(p, fps=25)
    assert back.ids == ids and back.frame0 == 12 and back.fps == 25
    assert np.array_equal(back.positions, m.positions)          # repr: bit-equal floats


def test_absent_individuals_round_trip(tmp_path):
    m = motion([1, 2, 3], F=6)
    P = np.array(m.positions)
    P[:2, 1] = np.nan                     # 2 arrives late
    P[4:, 2] = np.nan                     # 3 leaves early
    m = m.with_(positions=P)
    back = read_motion(write_csv(m, tmp_path / "m.csv"), fps=25)
    assert back.ids == [1, 3, 2]                      # in order of first appearance (documented)
    assert np.array_equal(back.select([1, 2, 3]).positions, P, equal_nan=True)
    assert len((tmp_path / "m.csv").read_text().splitlines()) == 1 + int(m.present.sum())


def test_source_frame_numbers_line_up_with_the_original(tmp_path):
    src = tmp_path / "src.csv"
    src.write_text("frame,agent,x,y\n100,1,0,0\n110,1,1,0\n120,1,2,0\n")
    m = read_motion(src, fps=2.5)
    assert m.meta["stride"] == 10 and m.n_frames == 3
    out = write_csv(m.window(1, 3), tmp_path / "out.csv", frame_numbers="source")
    assert [l.split(",")[0] for l in out.read_text().splitlines()[1:]] == ["110", "120"]
    with pytest.raises(StvizError, match="frame_numbers='source' needs"):
        write_csv(motion([1]), tmp_path / "x.csv", frame_numbers="source")
    with pytest.raises(StvizError, match="frame_numbers must be"):
        write_csv(m, tmp_path / "x.csv", frame_numbers="time")


def test_write_refuses_to_replace_its_source(tmp_path):
    src = tmp_path / "src.csv"
    write_csv(motion([1, 2]), src)
    m = read_motion(src, fps=25)
    before = src.read_bytes()
    with pytest.raises(StvizError):
        write_csv(m, src)
    assert src.read_bytes() == before


@pytest.mark.parametrize("text, msg", [
    ("frame,agent,x,y\n0,1,0,0\n1,1,zz,0\n", r"line 3: unparsable x 'zz' \(individual 1, frame 1\)"),
    ("frame,agent,x\n0,1,0\n", r"line 1: CSV header lacks column\(s\) y"),
    ("frame,agent,x,y\n0,1,0,0\n0,1,1,1\n", r"duplicate rows for individual 1 at frame 0 \(lines 2 and 3\)"),
    ("frame,agent,x,y\n0,1,0,0\n1,1,nan,0\n", r"line 3: individual 1 frame 1: NaN position"),
    ("frame,agent,x,y\n0,1,0,0\n1,,1,0\n", r"line 3: empty id"),
    ("frame,agent,x,y\n", "no data rows"),
    ("", "empty file"),
])
def test_a_malformed_file_is_named_with_its_line(tmp_path, text, msg):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(StvizError, match=r"bad\.csv: " + msg):
        read_motion(p, fps=10)


def test_header_names_in_any_order_case_and_spacing_extra_columns_ignored(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text(" Y , note, AGENT ,X,Frame\n2,hello,7,1,0\n3,x,7,1.5,1\n")
    m = read_motion(p, fps=10)
    assert m.ids == [7] and np.array_equal(m.positions[:, 0], [[1, 2], [1.5, 3]])


def test_parse_csv_and_csv_ids():
    r = parse_csv("frame,agent,x,y\n0,a,1,2\n1,a,2,3\n", "mem")
    assert list(r.agents) == ["a"] and len(r.codes) == 2
    assert csv_ids(["1", "2"])[0] == [1, 2]
    assert csv_ids(["1", "a"])[0] == ["1", "a"]             # mixed: all as written


def test_is_csv_name():
    assert is_csv_name("a.csv") and is_csv_name("a.CSV.gz") and is_csv_name("dir.x/a.csv.xz")
    assert not is_csv_name("a.txt") and not is_csv_name("a.csv.zip") and not is_csv_name("csv")
