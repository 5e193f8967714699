"""solver.io.jupedsim: write_jupedsim -> read_jupedsim round-trips positions,
fps and frame numbers exactly in JuPedSim's layout; bad databases are named."""
import sqlite3

import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.jupedsim import DATABASE_VERSION, read_jupedsim, write_jupedsim
from solver.motion import Motion

pytest.importorskip("pedpy")


def motion(ids=(4, 9), frame0=7):
    P = np.random.default_rng(0).standard_normal((5, len(ids), 2)) * 10
    P[0, 1] = np.nan                                 # the second arrives at row 1
    return Motion(P, list(ids), 10.0, frame0=frame0)


def test_round_trip_is_exact(tmp_path):
    m = motion()
    p = write_jupedsim(m, tmp_path / "t.sqlite")
    back = read_jupedsim(p)
    assert back.ids == [4, 9] and back.fps == 10.0 and back.frame0 == 7
    assert np.array_equal(back.positions, m.positions, equal_nan=True)
    wkt = back.meta["jupedsim"]["geometry_wkt"]
    assert wkt.startswith("POLYGON")


def test_the_layout_is_jupedsims(tmp_path):
    m = motion()
    p = write_jupedsim(m, tmp_path / "t.sqlite")
    con = sqlite3.connect(p)
    meta = dict(con.execute("select key, value from metadata"))
    assert meta["version"] == str(DATABASE_VERSION) and float(meta["fps"]) == 10
    rows = con.execute("select frame, id, pos_x, pos_y, ori_x, ori_y from trajectory_data").fetchall()
    assert len(rows) == int(m.present.sum()) and min(r[0] for r in rows) == 0
    assert all(abs(np.hypot(r[4], r[5]) - 1) < 1e-12 for r in rows)   # unit walking directions
    assert con.execute("select count(*) from frame_data").fetchone()[0] == m.n_frames
    con.close()


def test_named_individuals_are_numbered_and_their_names_kept(tmp_path):
    p = write_jupedsim(motion(ids=("ann", "bo")), tmp_path / "n.sqlite")
    con = sqlite3.connect(p)
    assert con.execute("select id, name from stviz_agent_names order by id").fetchall() == [(1, "ann"), (2, "bo")]
    con.close()
    assert read_jupedsim(p).ids == [1, 2]


def test_bad_databases_are_named(tmp_path):
    p = write_jupedsim(motion(), tmp_path / "t.sqlite")
    with pytest.raises(StvizError, match="fps=25 given, but the file says 10"):
        read_jupedsim(p, fps=25)
    con = sqlite3.connect(p)
    con.execute("update metadata set value = '3' where key = 'version'")
    con.commit()
    con.close()
    with pytest.raises(StvizError, match=r"t\.sqlite: .*unsupported JuPedSim database version '3'"):
        read_jupedsim(p)
    junk = tmp_path / "junk.sqlite"
    junk.write_text("hello")
    with pytest.raises(StvizError, match=r"junk\.sqlite: not a JuPedSim trajectory file"):
        read_jupedsim(junk)
    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("create table foo (x)")
    con.commit()
    con.close()
    with pytest.raises(StvizError, match="no|not contain a 'trajectory_data' table"):
        read_jupedsim(other)


def test_write_refuses_its_source_and_leaves_it(tmp_path):
    p = write_jupedsim(motion(), tmp_path / "t.sqlite")
    m = read_jupedsim(p)
    before = p.read_bytes()
    with pytest.raises(StvizError):
        write_jupedsim(m, p)
    assert p.read_bytes() == before
