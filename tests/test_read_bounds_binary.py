"""Hostile binary and structured trajectory files (PDA HDF5, JuPedSim SQLite,
Vadere): each is refused with one line naming the cause (and the limit, where
a limit decides), without opening files outside it, within bounded memory.

The CLI cases run in one subprocess whose address space is capped at 2 GB
(resource.RLIMIT_AS): a reader that allocates past it dies with a MemoryError
or a kill instead of the expected exit 2 and message.  The subprocess timeout
is only a hang guard (a FIFO that a reader opened would block forever)."""
from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from solver.errors import StvizError
from solver.io import read_motion

h5py = pytest.importorskip("h5py")
pytest.importorskip("pedpy")

ROOT = Path(__file__).resolve().parents[1]
AS_LIMIT = 2 << 30

_DRIVER = r"""
import io, json, resource, sys, contextlib
resource.setrlimit(resource.RLIMIT_AS, (%d, %d))
from stviz.cli import main
out = []
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main(argv)
        except SystemExit as e:
            rc = e.code
        except BaseException as e:          # MemoryError, a traceback: the test fails
            rc = "%%s: %%s" %% (type(e).__name__, e)
    out.append([rc, err.getvalue()])
print(json.dumps(out))
""" % (AS_LIMIT, AS_LIMIT)


def bounded_cli(cases, timeout=300):
    """Run each argv list through stviz's main in one subprocess capped at 2 GB of
    address space; [(exit status, stderr)] in order."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    argv = [[str(a) for a in case] for case in cases]
    proc = subprocess.run([sys.executable, "-c", _DRIVER, json.dumps(argv)], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def one_line(result, *words):
    rc, err = result
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("stviz: reading")]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("stviz: error: "), result
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# -- PDA HDF5 ---------------------------------------------------------------------------------
DT = np.dtype([("id", "<i8"), ("frame", "<i8"), ("x", "<f8"), ("y", "<f8")])
WKT = "POLYGON ((0 0, 10 0, 10 10, 0 10, 0 0))"


def rows(n_frames=5, n_agents=2):
    out = np.zeros(n_frames * n_agents, DT)
    f, a = np.divmod(np.arange(n_frames * n_agents), n_agents)
    out["id"], out["frame"], out["x"], out["y"] = a + 1, f, 0.1 * f, a
    return out


def h5(path, make, fps=10.0):
    """An HDF5 file whose 'trajectory' is made by make(file) (it may return a dataset
    to get the fps attribute)."""
    with h5py.File(path, "w") as f:
        f.attrs["wkt_geometry"] = WKT
        ds = make(f)
        if ds is not None and fps is not None:
            ds.attrs["fps"] = fps
    return path


@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "fifo"
    os.mkfifo(p)
    return p


def pda_cases(d, fifo):
    """(file, extra CLI args, words the one-line error must hold)."""
    def ext_storage(target):
        return lambda f: f.create_dataset("trajectory", shape=(1000,), dtype=DT,
                                          external=[(str(target), 0, h5py.h5f.UNLIMITED)])

    def ext_link(target):
        def make(f):
            f["trajectory"] = h5py.ExternalLink(str(target), "/trajectory")
        return make

    def virtual(target):
        def make(f):
            lay = h5py.VirtualLayout(shape=(1000,), dtype=DT)
            lay[:] = h5py.VirtualSource(str(target), "trajectory", shape=(1000,), dtype=DT)
            return f.create_virtual_dataset("trajectory", lay)
        return make

    def soft(f):
        f.create_dataset("elsewhere", data=rows()).attrs["fps"] = 10.0
        f["trajectory"] = h5py.SoftLink("/elsewhere")

    def huge_gzip(f):                      # 1.5e8 declared rows, 2 chunks written: ~ 2 KB on disk
        ds = f.create_dataset("trajectory", shape=(150_000_000,), dtype=DT, chunks=(1 << 16,),
                              compression="gzip")
        ds[: 1 << 17] = np.zeros(1 << 17, DT)
        return ds

    def fat_rows(f):                       # 2000 rows of 100 KB: 200 MB inflated from a few KB
        dt = np.dtype(DT.descr + [("pad", "S100000")])
        ds = f.create_dataset("trajectory", shape=(2000,), dtype=dt, chunks=(8,), compression="gzip")
        ds[:] = np.zeros(2000, dt)
        return ds

    def big_chunk(f):                      # one chunk of 1 GB inflated to read a row
        return f.create_dataset("trajectory", shape=(10,), maxshape=(None,), dtype=DT,
                                chunks=(1 << 25,), compression="gzip")

    def typed(field_type):
        def make(f):
            dt = np.dtype([("id", "<i8"), ("frame", "<i8"), ("x", field_type), ("y", "<f8")])
            return f.create_dataset("trajectory", shape=(4,), dtype=dt)
        return make

    def nan_frames(f):
        r = rows().astype([("id", "<i8"), ("frame", "<f8"), ("x", "<f8"), ("y", "<f8")])
        r["frame"][3] = np.nan
        return f.create_dataset("trajectory", data=r)

    def repeated(f):
        r = rows()
        r["frame"][2:4] = r["frame"][0:2]
        return f.create_dataset("trajectory", data=r)

    def far_frames(f):
        r = rows()
        r["frame"][-1] = 1 << 62
        return f.create_dataset("trajectory", data=r)

    def far_x(f):
        r = rows()
        r["x"][5] = 1e300
        return f.create_dataset("trajectory", data=r)

    def int_5000_digits(f):               # a 16 800-bit integer field: no numpy type
        big = h5py.h5t.STD_I64LE.copy()
        big.set_size(2100)
        big.set_precision(2100 * 8)
        ct = h5py.h5t.create(h5py.h5t.COMPOUND, 24 + 2100)
        for key, at, t in ((b"id", 0, h5py.h5t.STD_I64LE), (b"frame", 8, big),
                           (b"x", 2108, h5py.h5t.IEEE_F64LE), (b"y", 2116, h5py.h5t.IEEE_F64LE)):
            ct.insert(key, at, t)
        return h5py.Dataset(h5py.h5d.create(f.id, b"trajectory", ct, h5py.h5s.create_simple((4,))))

    urandom_storage = "/dev/urandom"
    return [
        (h5(d / "ext_passwd.h5", ext_storage("/etc/passwd")), [], ["external file", "/etc/passwd"]),
        (h5(d / "ext_urandom.h5", ext_storage(urandom_storage)), [], ["external file", "/dev/urandom"]),
        (h5(d / "ext_fifo.h5", ext_storage(fifo)), [], ["external file", "fifo"]),
        (h5(d / "link_zero.h5", ext_link("/dev/zero")), [], ["external link", "/dev/zero"]),
        (h5(d / "link_fifo.h5", ext_link(fifo)), [], ["external link"]),
        (h5(d / "vds_fifo.h5", virtual(fifo)), [], ["virtual dataset"]),
        (h5(d / "vds_urandom.h5", virtual("/dev/urandom")), [], ["virtual dataset"]),
        (h5(d / "soft.h5", soft), [], ["soft link", "/elsewhere"]),
        (h5(d / "huge_gzip.h5", huge_gzip), [], ["more than 10000000 data rows", "150000000",
                                                "--max-rows"]),
        (h5(d / "huge_gzip.h5", huge_gzip), ["--max-rows", "0"], ["--max-bytes"]),
        (h5(d / "fat_rows.h5", fat_rows), ["--max-bytes", "10000000"],
         ["more than 10000000 bytes", "--max-bytes"]),
        (h5(d / "big_chunk.h5", big_chunk), [], ["chunks are", "inflated whole"]),
        (h5(d / "strings.h5", typed(h5py.string_dtype())), [], ["field 'x'", "not a plain number"]),
        (h5(d / "nested.h5", typed([("a", "<f8"), ("b", "<f8")])), [], ["field 'x'",
                                                                         "not a plain number"]),
        (h5(d / "subarray.h5", typed(("<f8", (3,)))), [], ["field 'x'", "not a plain number"]),
        (h5(d / "plain.h5", lambda f: f.create_dataset("trajectory", data=np.zeros((4, 4)))), [],
         ["does not contain the fields", "'id'"]),
        (h5(d / "group.h5", lambda f: f.create_group("trajectory"), fps=None), [], ["is a group"]),
        (h5(d / "two_d.h5", lambda f: f.create_dataset("trajectory", shape=(3, 3), dtype=DT)), [],
         ["shape (3, 3)"]),
        (h5(d / "null.h5", lambda f: f.create_dataset("trajectory", data=h5py.Empty(DT))), [],
         ["has no data space"]),
        (h5(d / "no_fps.h5", lambda f: f.create_dataset("trajectory", data=rows()), fps=None), [],
         ["'fps' attribute"]),
        (h5(d / "fps_text.h5", lambda f: f.create_dataset("trajectory", data=rows()), fps="fast"),
         [], ["'fps' attribute", "not a number"]),
        (h5(d / "fps_array.h5", lambda f: f.create_dataset("trajectory", data=rows()),
            fps=np.ones(1000)), [], ["'fps' attribute has shape (1000,)"]),
        (h5(d / "nan_frames.h5", nan_frames), [], ["frame nan is not an integer"]),
        (h5(d / "repeated.h5", repeated), [], ["duplicate rows for individual 1 at frame 0"]),
        (h5(d / "int5000.h5", int_5000_digits), [], ["type is not one of plain numbers"]),
        (h5(d / "far.h5", far_frames), [], ["far.h5", "beyond +-1e+15"]),
        (h5(d / "far_x.h5", far_x), [], ["individual 2 frame 2: position (1e+300, 1) beyond +-1e+08 m"]),
        (h5(d / "empty.h5", lambda f: f.create_dataset("trajectory", shape=(0,), dtype=DT)), [],
         ["no trajectory rows"]),
    ]


def test_hostile_pda_files_are_one_line_errors_in_bounded_memory(tmp_path, fifo):
    cases = pda_cases(tmp_path, fifo)
    huge = tmp_path / "huge_gzip.h5"
    assert huge.stat().st_size < 100_000           # the declared rows cost nothing on disk
    results = bounded_cli([["apply", p, *extra, "-o", tmp_path / "out.csv"] for p, extra, _ in cases])
    for (p, _, words), result in zip(cases, results):
        one_line(result, str(p), *words)
    assert not (tmp_path / "out.csv").exists()


def test_a_file_named_h5_that_is_not_hdf5(tmp_path):
    text = tmp_path / "fake.h5"
    text.write_bytes(b"\x00\x01binary junk" * 100)
    with pytest.raises(StvizError, match="fake.h5.*not an HDF5 file"):
        read_motion(text, format="pda")
    cut = tmp_path / "cut.h5"
    h5(cut, lambda f: f.create_dataset("trajectory", data=rows()))
    cut.write_bytes(cut.read_bytes()[:600])                # magic, then the file stops
    with pytest.raises(StvizError, match="cut.h5.*cannot read PDA HDF5 file"):
        read_motion(cut)


def test_a_good_pda_file_reads_in_blocks_exactly(tmp_path, monkeypatch):
    from solver.io import pda
    monkeypatch.setattr(pda, "BLOCK_ROWS", 7)                  # several blocks, a partial last
    p = h5(tmp_path / "good.h5", lambda f: f.create_dataset("trajectory", data=rows(9, 3),
                                                            chunks=(4,), compression="gzip"))
    m = read_motion(p)
    assert m.positions.shape == (9, 3, 2) and m.fps == 10 and m.ids == [1, 2, 3]
    assert np.allclose(m.positions[:, 0, 0], 0.1 * np.arange(9))
    assert m.meta["walkable_wkt"].startswith("POLYGON")
    with pytest.raises(StvizError, match="more than 26 data rows.*has 27"):
        read_motion(p, max_rows=26)
    assert read_motion(p, max_rows=27).positions.shape == (9, 3, 2)


# -- JuPedSim SQLite --------------------------------------------------------------------------
JPS = ("CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL, "
       "pos_x REAL NOT NULL, pos_y REAL NOT NULL, ori_x REAL NOT NULL, ori_y REAL NOT NULL);"
       "CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL);"
       "CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL);")
GOOD_ROWS = [(f, a, 0.1 * f, float(a)) for f in range(5) for a in (1, 2)]
SLOW = "(WITH RECURSIVE c(n) AS (SELECT 0 UNION ALL SELECT n + 1 FROM c) SELECT max(n) FROM c)"


def db(path, schema=JPS, rows=GOOD_ROWS, meta=(("version", "2"), ("fps", "10")), extra=""):
    if path.exists():
        path.unlink()
    con = sqlite3.connect(path)
    con.executescript(schema)
    if meta is not None and "TABLE metadata" in schema:
        con.executemany("INSERT INTO metadata VALUES(?, ?)", meta)
    if "TABLE geometry" in schema:
        con.execute("INSERT INTO geometry VALUES(1, ?)", (WKT,))
    if rows and "TABLE trajectory_data" in schema:
        con.executemany("INSERT INTO trajectory_data (frame, id, pos_x, pos_y, ori_x, ori_y) "
                        "VALUES(?, ?, ?, ?, 1.0, 0.0)", rows)
    con.executescript(extra)
    con.commit()
    con.close()
    return path


def sqlite_cases(d):
    no_traj = JPS.split(";", 1)[1]
    view_cols = no_traj + (f"CREATE VIEW trajectory_data AS SELECT 0 AS frame, 1 AS id, "
                           f"{SLOW} AS pos_x, 0.0 AS pos_y;")
    meta_view = JPS.replace("CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, "
                            "value TEXT NOT NULL);", "") + (
        f"CREATE VIEW metadata AS SELECT 'fps' AS key, {SLOW} AS value;")
    generated = JPS.replace("pos_x REAL NOT NULL,", "px REAL, pos_x REAL GENERATED ALWAYS AS "
                            "(px * 1) VIRTUAL,")
    nullable = JPS.replace(" NOT NULL", "")
    many = [(f, 1, 0.0, 0.0) for f in range(3000)]
    big = "x" * (20 << 20)
    return [
        (db(d / "view_cols.sqlite", view_cols, rows=()), [], ["'trajectory_data' is a view"]),
        (db(d / "view_cols.sqlite", view_cols, rows=()), ["--max-rows", "0"], ["is a view"]),
        (db(d / "meta_view.sqlite", meta_view, meta=None), [], ["'metadata' is a view"]),
        (db(d / "generated.sqlite", generated, rows=()), [], ["pos_x", "computed"]),
        (db(d / "fts.sqlite", no_traj + "CREATE VIRTUAL TABLE trajectory_data USING "
                                        "fts5(frame, id, pos_x, pos_y);", rows=()), [],
         ["virtual table"]),
        (db(d / "v99.sqlite", meta=(("version", "99"), ("fps", "10"))), [],
         ["unsupported JuPedSim database version '99'", "supported: 1, 2"]),
        (db(d / "vlong.sqlite", meta=(("version", "9" * 5000), ("fps", "10"))), [],
         ["unsupported JuPedSim database version", "supported: 1, 2"]),
        (db(d / "vtext.sqlite", meta=(("version", "two"), ("fps", "10"))), [],
         ["version 'two'"]),
        (db(d / "fps_long.sqlite", meta=(("version", "2"), ("fps", "9" * 5000))), [],
         ["fps", "not a number"]),
        (db(d / "f0_long.sqlite", meta=(("version", "2"), ("fps", "10"),
                                        ("stviz_frame0", "7" * 5000))), [],
         ["stviz_frame0", "not an integer"]),
        (db(d / "f0_far.sqlite", meta=(("version", "2"), ("fps", "10"),
                                       ("stviz_frame0", str(10 ** 16)))), [],
         ["stviz_frame0 '10000000000000000'"]),
        (db(d / "f0_edge.sqlite", meta=(("version", "2"), ("fps", "10"),
                                        ("stviz_frame0", str(10 ** 15)))), [],
         ["beyond +-1e+15"]),                     # frame0 + frame 4 passes the bound
        (db(d / "digits.sqlite", rows=[("1" * 5000, 1, 0.0, 0.0)] + GOOD_ROWS), [],
         ["trajectory_data frame inf is beyond +-1e+15"]),        # SQLite made it a REAL
        (db(d / "nan.sqlite", nullable, rows=GOOD_ROWS + [(float("nan"), 1, 0.0, 0.0)]), [],
         ["row 11: frame is missing (NULL)"]),                     # SQLite stores NaN as NULL
        (db(d / "nan_x.sqlite", nullable, rows=[(0, 1, float("nan"), 0.0)]), [],
         ["pos_x is missing (NULL)"]),
        (db(d / "inf.sqlite", rows=GOOD_ROWS + [(float("inf"), 1, 0.0, 0.0)]), [],
         ["trajectory_data frame inf is beyond +-1e+15"]),
        (db(d / "repeated.sqlite", rows=GOOD_ROWS + GOOD_ROWS[:1]), [],
         ["duplicate rows for individual 1 at frame 0"]),
        (db(d / "text_x.sqlite", rows=[(0, 1, "left", 0.0)]), [], ["pos_x is 'left', not a number"]),
        (db(d / "blob_id.sqlite", rows=[(0, b"\x00\x1b[31m", 0.0, 0.0)]), [],
         ["id is b'\\x00\\x1b[31m'"]),
        (db(d / "big_cell.sqlite", rows=[(0, 1, big, 0.0)]), [],
         ["larger than 16777216 bytes"]),
        (db(d / "many.sqlite", rows=many), ["--max-rows", "1000"],
         ["table trajectory_data has more than 1000 rows", "--max-rows"]),
        (db(d / "no_meta.sqlite", JPS.replace("CREATE TABLE metadata(key TEXT NOT NULL UNIQUE "
                                              "PRIMARY KEY, value TEXT NOT NULL);", "")), [],
         ["does not contain a 'metadata' table"]),
        (db(d / "empty_rows.sqlite", rows=()), [], ["seems to be empty"]),
        (db(d / "two_fps.sqlite", JPS.replace("key TEXT NOT NULL UNIQUE PRIMARY KEY", "key TEXT"),
            meta=(("version", "2"), ("fps", "10"), ("fps", "25"))), [], ["more than one 'fps'"]),
        (db(d / "blob_fps.sqlite", JPS.replace("value TEXT NOT NULL", "value BLOB"),
            meta=(("version", "2"), ("fps", b"\x1b[2J"))), [], ["metadata fps b'\\x1b[2J' is not a number"]),
    ]


def test_hostile_sqlite_files_are_one_line_errors_in_bounded_memory(tmp_path):
    cases = sqlite_cases(tmp_path)
    zero = tmp_path / "zero.sqlite"
    zero.write_bytes(b"")
    cases.append((zero, [], ["empty file"]))
    results = bounded_cli([["apply", p, *extra, "-o", tmp_path / "out.csv"] for p, extra, _ in cases])
    for (p, _, words), result in zip(cases, results):
        one_line(result, str(p), *words)
    assert not (tmp_path / "out.csv").exists()


def test_a_zero_byte_sqlite_file_is_not_a_database(tmp_path):
    zero = tmp_path / "zero.sqlite"
    zero.write_bytes(b"")
    with pytest.raises(StvizError, match="zero.sqlite: not a JuPedSim trajectory file .not an SQLite"):
        read_motion(zero, format="jupedsim")


def test_sqlite_queries_stop_at_their_step_budget(tmp_path, monkeypatch):
    from solver.io import jupedsim
    p = db(tmp_path / "many.sqlite", rows=[(f, 1, 0.0, 0.0) for f in range(20000)])
    assert read_motion(p).n_frames == 20000
    monkeypatch.setattr(jupedsim, "SQLITE_STEPS_PER_ROW", 0)      # any query is over budget
    with pytest.raises(StvizError, match="many.sqlite: an SQLite query ran 0 steps without "
                                         "finishing.*--max-rows"):
        read_motion(p)


def test_sqlite_with_trigger_gaps_and_extra_tables_reads_exactly_and_stays_unchanged(tmp_path):
    rows_ = [(f, a, 0.5 * f + a, -float(a)) for f in range(4) for a in (3, 8)]
    p = db(tmp_path / "odd.sqlite", rows=(), extra=(
        "CREATE TABLE log(t TEXT);"
        "CREATE TRIGGER t_ins AFTER INSERT ON trajectory_data BEGIN INSERT INTO log VALUES('x'); END;"
        "CREATE TRIGGER t_upd AFTER UPDATE ON metadata BEGIN DELETE FROM trajectory_data; END;"))
    con = sqlite3.connect(p)
    for k, (f, a, x, y) in enumerate(rows_):                     # rowids a billion apart
        con.execute("INSERT INTO trajectory_data (rowid, frame, id, pos_x, pos_y, ori_x, ori_y) "
                    "VALUES(?, ?, ?, ?, ?, 1, 0)", (1 + k * 1_000_000_000, f, a, x, y))
    con.commit()
    con.close()
    before = p.read_bytes()
    m = read_motion(p, max_rows=len(rows_))
    assert m.ids == [3, 8] and m.positions.shape == (4, 2, 2)
    assert m.positions[:, 1].tolist() == [[0.5 * f + 8, -8.0] for f in range(4)]
    assert p.read_bytes() == before and sorted(x.name for x in tmp_path.iterdir()) == ["odd.sqlite"]


def test_own_sqlite_export_keeps_frame_numbers(tmp_path):
    from solver.io import write_jupedsim
    from solver.motion import Motion
    pos = np.zeros((6, 2, 2))
    pos[:, 0, 0] = np.arange(6)
    pos[:, 1, 1] = np.arange(6)
    pos[:2, 1] = np.nan                                            # agent 2 enters late
    for frame0 in (0, 7, -3, 123456):
        m = Motion(pos, [1, 2], 10.0, frame0, "src.csv", {})
        back = read_motion(write_jupedsim(m, tmp_path / f"f{frame0}.sqlite"))
        assert back.frame0 == frame0
        assert np.array_equal(back.positions, pos, equal_nan=True) and back.ids == [1, 2]
    # a foreign file without the key: frame numbers as written
    p = db(tmp_path / "plain.sqlite", rows=[(f + 40, 1, 0.0, 0.0) for f in range(3)])
    assert read_motion(p).frame0 == 40


# -- Vadere -----------------------------------------------------------------------------------
VADERE_HEADER = ("#IDXCOLUMN=1,DATACOLUMN=7,SEPARATOR=' '\n"
                 "pedestrianId simTime endTime-PID1 startX-PID1 startY-PID1 endX-PID1 endY-PID1 "
                 "targetId-PID2\n")
FIXTURE = ROOT / "tests" / "data" / "pedpy_formats" / "vadere_postvis.traj"


def traj(path, steps):
    """A postvis.traj of (id, time, x, y) steps (written as text, so any token goes)."""
    path.write_text(VADERE_HEADER + "".join(f"{p} {t} 0 {x} {y} 0 0 1\n" for p, t, x, y in steps))
    return path


def vadere_cases(d):
    ok = [(1, 0.0, 0.0, 0.0), (1, 0.4, 0.5, 0.0)]
    return [
        (FIXTURE, ["--fps", "1e6"], ["at 1000000 fps makes", "more than 10000000 data rows",
                                     "--max-rows"]),
        (traj(d / "step1e7.traj", ok[:1] + [(1, 1e7, 1.0, 0.0)]), ["--fps", "10"],
         ["makes 100000001 rows", "pedestrian 1 alone spans 100000001 frames", "--fps"]),
        (traj(d / "step1e9.traj", ok[:1] + [(1, 1e9, 1.0, 0.0)]), ["--fps", "10"],
         ["makes 10000000001 rows"]),
        (traj(d / "step1e9.traj", ok[:1] + [(1, 1e9, 1.0, 0.0)]), ["--fps", "10", "--max-rows", "0"],
         ["10000000001 frames x 1 pedestrians", "more than 100000000 cells"]),
        (traj(d / "far.traj", ok[:1] + [(1, 1e15, 1.0, 0.0)]), ["--fps", "10"],
         ["simTime 1000000000000000 s at 10 fps", "beyond +-1e+15"]),
        (traj(d / "big_id.traj", [("7" * 5000, 0.0, 0, 0), ("7" * 5000, 0.4, 1, 0)]),
         ["--fps", "10"], ["too large for a 64-bit integer"]),
        (traj(d / "big_time.traj", [(1, "1" * 5000, 0, 0)] + ok), ["--fps", "10"],
         ["simTime inf is not a finite number"]),
        (traj(d / "nan_time.traj", ok + [(1, "nan", 0, 0)]), ["--fps", "10"],
         ["data row 3 (pedestrian 1): simTime nan"]),
        (traj(d / "nan_x.traj", ok + [(1, 0.8, "nan", 0)]), ["--fps", "10"],
         ["data row 3 (pedestrian 1): position (nan, 0)"]),
        (traj(d / "inf_y.traj", ok + [(1, 0.8, 0, "-inf")]), ["--fps", "10"], ["position (0, -inf)"]),
        (traj(d / "repeat.traj", ok + [(1, 0.4, 0.7, 0.0)]), ["--fps", "10"],
         ["pedestrian 1: simTime repeats 0.4 (data rows 2 and 3)"]),
        (traj(d / "back.traj", ok + [(1, 0.2, 0.7, 0.0)]), ["--fps", "10"],
         ["pedestrian 1: simTime goes back from 0.4 (data rows 2 and 3)"]),
        (traj(d / "single.traj", ok + [(2, 0.3, 0, 0)]), ["--fps", "10"],
         ["pedestrian 2's steps (0.3..0.3 s) are too short"]),
        (traj(d / "within.traj", ok + [(2, 0.01, 0, 0), (2, 0.02, 0, 0)]), ["--fps", "10"],
         ["pedestrian 2's steps (0.01..0.02 s) are too short"]),
        (traj(d / "text.traj", ok + [(1, 0.8, "left", 0)]), ["--fps", "10"],
         ["Vadere data lacks numeric", "'left'"]),
        (traj(d / "lines.traj", [(1, 0.1 * k, 0.1 * k, 0) for k in range(3000)]),
         ["--fps", "10", "--max-rows", "1000"], ["more than 1000 data rows (at line 1003)"]),
        (traj(d / "dense.traj", [(1, 0.1 * k, 0.1 * k, 0) for k in range(500)]),
         ["--fps", "1000", "--max-rows", "10000"], ["at 1000 fps makes 49901 rows",
                                                    "more than 10000 data rows"]),
    ]


def test_hostile_vadere_files_are_one_line_errors_in_bounded_memory(tmp_path):
    cases = vadere_cases(tmp_path)
    results = bounded_cli([["apply", p, *extra, "-o", tmp_path / "out.csv"] for p, extra, _ in cases])
    for (p, _, words), result in zip(cases, results):
        one_line(result, str(p), *words)
    assert not (tmp_path / "out.csv").exists()


def test_vadere_sampling_matches_pedpys_rule(tmp_path):
    """Negative and uneven times, several pedestrians interleaved: the same rows as
    PedPy's own resampling (which is quadratic in the number of pedestrians)."""
    from pedpy.io.vadere_loader import _event_driven_traj_to_const_frame_rate
    rng = np.random.default_rng(4)
    steps = []
    for p in (5, 2, 9):
        t = np.cumsum(rng.uniform(0.05, 0.7, 12)) - 2.0 + p * 0.1
        steps += [(p, round(float(ti), 4), round(float(rng.normal()), 4), round(float(p + ti), 4))
                  for ti in t]
    steps.sort(key=lambda s: s[1])                         # interleaved by time, as Vadere may
    path = traj(tmp_path / "mix.traj", steps)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        m = read_motion(path, fps=7.5)
    import pandas as pd
    df = pd.DataFrame(steps, columns=["id", "time", "x", "y"])
    ref = _event_driven_traj_to_const_frame_rate(traj_dataframe=df, frame_rate=7.5,
                                                 ignore_too_short_trajectories=False)
    assert m.frame0 == int(ref["frame"].min()) < 0
    for a in (5, 2, 9):
        mine = m.positions[:, m.ids.index(a)]
        theirs = ref[ref["id"] == a].sort_values("frame")
        rows_ = theirs["frame"].to_numpy() - m.frame0
        assert np.allclose(mine[rows_], theirs[["x", "y"]].to_numpy(), atol=1e-12)
        assert np.isnan(np.delete(mine[:, 0], rows_)).all()


def test_many_vadere_pedestrians_read_exactly(tmp_path):
    n = 3000
    steps = [(p, round(0.1 * (p % 50) + k * 0.4, 2), k * 0.5, p * 0.01) for p in range(n) for k in range(2)]
    with pytest.warns(UserWarning, match="many.traj: sampled at 10 fps"):
        m = read_motion(traj(tmp_path / "many.traj", steps), fps=10)
    assert m.n_agents == n and m.ids[:3] == [0, 50, 100]        # by first frame, then id
    j = m.ids.index(1234)                      # steps at 3.4 s and 3.8 s: frames 34..38
    assert np.allclose(m.positions[34 - m.frame0:39 - m.frame0, j, 0], [0, 0.125, 0.25, 0.375, 0.5])
    assert m.present[:, j].sum() == 5


def test_vadere_sample_an_ulp_before_a_first_step_stays_with_its_pedestrian(tmp_path):
    # 0.1 + 0.2 = 0.30000000000000004: its first frame, 3, is at 0.3 s, an ulp earlier
    steps = [(1, 0.0, 100.0, 100.0), (1, 1.0, 200.0, 100.0),
             (2, 0.1 + 0.2, 5.0, 0.0), (2, 0.5, 7.0, 0.0)]
    path = tmp_path / "ulp.traj"
    path.write_text(VADERE_HEADER + "".join(f"{p} {t!r} 0 {x} {y} 0 0 1\n" for p, t, x, y in steps))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        m = read_motion(path, fps=10)
    j = m.ids.index(2)
    assert m.present[:, j].tolist() == [False] * 3 + [True] * 3 + [False] * 5
    assert np.allclose(m.positions[3:6, j, 0], [5.0, 6.0, 7.0], atol=1e-9)
    assert np.allclose(m.positions[:, 0, 0], 100 + 10 * np.arange(11))
