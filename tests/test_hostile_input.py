"""Issue 10, hostile input: every case that used to end in a traceback, a hang,
a runaway read or silent acceptance now ends in one StvizError naming the
cause (file, line, agent, frame, key), and the CLI prints it as one line."""
import contextlib
import errno
import gzip
import io
import os
import sqlite3
import subprocess
import time

import pytest

from solver import StvizError
from solver.io import read_limits, read_motion
from solver.scene.document import load_scene
from stviz.cli import main

from conftest import data_file


def _cli(*argv):
    """In-process stviz: (exit status, stdout, stderr); any traceback fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(map(str, argv)))
        except SystemExit as e:
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def _one_line(rc, err, *words):
    assert rc == 2, err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("stviz: reading")]
    assert len(lines) == 1 and lines[0].startswith("stviz: error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _csv(tmp_path, body, name="t.csv"):
    p = tmp_path / name
    p.write_text("frame,agent,x,y\n" + body)
    return p


# -- readers: what crashed at io.py:261 and in features.py -----------------------------------
@pytest.mark.parametrize("body, words", [
    ("0,1,0,0\n1e-10,1,1,0\n2e-10,1,2,0\n", ["line 3", "individual 1", "differ by less than 1e-09"]),
    ("0,1,0,0\n9.3e18,1,1,0\n", ["line 3", "individual 1", "frame number 9.3e+18 beyond +-1e+15"]),
    ("9.3e18,1,0,0\n9.3e18,2,1,0\n", ["line 2", "beyond +-1e+15"]),
    ("0,1,1e300,1e300\n0,2,0,0\n1,1,0,0\n1,2,1,1\n", ["line 2", "individual 1 frame 0", "beyond +-1e+08 m"]),
    ("0,1,-2e8,0\n", ["line 2", "individual 1", "(-200000000, 0) beyond"]),
])
def test_reader_bounds_frames_and_coordinates(tmp_path, body, words):
    p = _csv(tmp_path, body)
    with pytest.raises(StvizError) as e:
        read_motion(p, fps=10)
    for w in [str(p), *words]:
        assert w in str(e.value)


@pytest.mark.parametrize("fps", [1e300, 0.0, -1, float("nan"), 1e7, True, "x"])
def test_fps_out_of_range_is_named(tmp_path, fps):
    p = _csv(tmp_path, "0,1,0,0\n1,1,1,0\n")
    with pytest.raises(StvizError, match="fps must be"):
        read_motion(p, fps=fps)


SCENE = """[scene]
name = "hostile"
sample_every = 2
{head}
[[clips]]
name = "zara"
source = "{src}"
window = [0, 40]
{clip}
{rest}
"""


def _scene(tmp_path, head="", clip="", rest="", src=None):
    p = tmp_path / "s.toml"
    p.write_text(SCENE.format(head=head, clip=clip, rest=rest,
                              src=src or data_file("crowds_zara01.txt")))
    return p


@pytest.mark.parametrize("where, text, words", [
    ("head", "fps = 1e300", ["[scene] fps must be between 0.001 and 1e+06"]),
    ("clip", "fps = 1e300", ["clips[0] fps must be between 0.001 and 1e+06"]),
    ("head", "threshold = 1e300\n", ["[scene] threshold must be <= 1000"]),
    ("clip", "start = 1e300", ["clips[0] start must be <= 1e+15"]),
    ("clip", "translation = [1e300, 0]", ["clips[0] translation must lie within"]),
])
def test_huge_scene_numbers_are_named_errors(tmp_path, where, text, words):
    p = _scene(tmp_path, **{where: text}, rest='[[post]]\nop = "collisions"\n')
    rc, _, err = _cli("apply", p, "-o", tmp_path / "o.csv")
    _one_line(rc, err, *words)


def test_cli_fps_1e300_and_huge_coordinates_are_one_line_errors(tmp_path):
    rc, _, err = _cli("apply", data_file("crowds_zara01.txt"), "--fps", "1e300", "-o", tmp_path / "o.csv")
    _one_line(rc, err, "fps must be between 0.001 and 1e+06")
    big = "".join(f"{f},{a},{1e300 * (1 + a)},{1e300}\n" for f in range(4) for a in (1, 2, 3))
    src = _csv(tmp_path, big, "far.csv")
    scene = tmp_path / "far.toml"
    scene.write_text(f'[[clips]]\nsource = "{src}"\nfps = 10\n[[constraints]]\nop = "pin"\n'
                     f'agent = 1\nsample = 0\n[[constraints]]\nop = "drag"\nagent = 2\nsample = 0\n'
                     f'by = [1.0, 0.0]\n')
    rc, _, err = _cli("apply", scene, "-o", tmp_path / "o.csv")
    _one_line(rc, err, "line 2", "individual 1", "beyond +-1e+08 m")


# -- scenes: the unchecked types and the silently accepted values, each named -------------------
@pytest.mark.parametrize("part, text, key", [
    ("clip", None, "source"),                                        # source = 5 (below)
    ("rest", "[graph]\nremoved_edges = 5\n", "removed_edges"),
    ("rest", '[graph]\nremoved_edges = [[1, 2, "x"]]\n', "removed_edges[0] sample"),
    ("rest", "[[constraints]]\nop = [1]\nagent = 1\nsample = 0\n", "unknown constraint op [1]"),
    ("rest", '[[constraints]]\nop = "pin"\nagent = {a = 1}\nsample = 0\n', "constraints[0] agent"),
    ("rest", '[[constraints]]\nop = "pin"\nagent = [[1]]\nsample = 0\n', "constraints[0] agent[0]"),
    ("rest", '[[compose]]\nop = "merge"\nclips = 5\n', "compose[0] clips"),
    ("rest", '[[compose]]\nop = "stitch"\nclips = 5\n', "compose[0] clips"),
    ("rest", '[[compose]]\nop = "split_time"\nclip = "zara"\nframe = 10\nnames = 5\n', "compose[0] names"),
    ("rest", '[[compose]]\nop = "stitch"\nclips = ["a", "b"]\nalpha = "x"\n', "compose[0] alpha"),
    ("clip", 'interpolate = "false"', "clips[0] interpolate must be true or false"),
    ("rest", '[[obstacles]]\ntype = "circle"\ncenter = [1, 1]\nradius = 1\ncolour = "red"\n',
     "unknown key 'colour'"),
    ("rest", '[[constraints]]\nop = "pin"\nagent = true\nsample = 0\n', "constraints[0] agent"),
    ("rest", '[[constraints]]\nop = "pin"\nagent = 1\nsample = 0\nframe = 0\n', "not both"),
    ("rest", '[[compose]]\nop = "stitch"\nclips = ["a", "b"]\nmatch = "xyz"\n', "compose[0] match"),
    ("rest", '[[compose]]\nop = "merge"\nclips = ["zara", "zara"]\n', "names a clip twice"),
    ("rest", '[[post]]\nop = "collisions"\nthreshold = 1e300\n', "option 'threshold' must be <= 1000"),
    ("rest", '[[post]]\nop = "collisions"\nmax_seconds = nan\n', "option 'max_seconds' must be finite"),
])
def test_bad_scene_values_are_errors_naming_the_key(tmp_path, part, text, key):
    if text is None:
        p = _scene(tmp_path)
        p.write_text(p.read_text().replace(f'source = "{data_file("crowds_zara01.txt")}"', "source = 5"))
    else:
        p = _scene(tmp_path, **{part: text})
    with pytest.raises(StvizError) as e:
        load_scene(p)
    assert key in str(e.value) and str(p) in str(e.value)


def test_an_added_edge_to_a_missing_agent_is_named(tmp_path):
    from solver.scene.replay import run_scene
    scene = load_scene(_scene(tmp_path, rest="[graph]\nadded_edges = [[1, 99999, 0]]\n"))
    with pytest.raises(StvizError, match=r"\[graph\] added_edges\[0\].*99999"):
        run_scene(scene)


def test_a_review_solver_that_is_not_a_table_is_named(tmp_path):
    scene = _scene(tmp_path)
    rv = tmp_path / "rv.toml"
    rv.write_text(f'[[scenes]]\nfile = "{scene}"\nsolver = "x"\n')
    rc, _, err = _cli("review", rv, "-o", tmp_path / "out")
    _one_line(rc, err, "scenes[0]: solver must be a table")
    assert not (tmp_path / "out").exists()


# -- messages ---------------------------------------------------------------------------------
def test_messages_show_plain_numbers_and_escape_control_characters(tmp_path):
    p = _csv(tmp_path, "0,1,nan,0\n")
    with pytest.raises(StvizError) as e:
        read_motion(p, fps=10)
    assert "NaN position (nan, 0)" in str(e.value) and "np.float64" not in str(e.value)
    for raw, shown in (("\x1b[31mred", "\\x1b[31mred"), ("a\x00b", "a\\x00b")):
        p = _csv(tmp_path, f"0,{raw},0,0\n0,{raw},1,0\n")
        with pytest.raises(StvizError) as e:
            read_motion(p, fps=10)
        assert shown in str(e.value) and "\x1b" not in str(e.value) and "\x00" not in str(e.value)
        rc, _, err = _cli("apply", p, "--fps", "10", "-o", tmp_path / "o.csv")
        line = _one_line(rc, err, shown)
        assert "\x1b" not in err and "\x00" not in err and line.isprintable()


def test_a_velocity_at_a_one_frame_clip_names_its_sample(tmp_path):
    src = _csv(tmp_path, "0,1,0,0\n0,2,1,0\n0,3,0,1\n", "one.csv")
    scene = tmp_path / "one.toml"
    scene.write_text(f'[[clips]]\nsource = "{src}"\nfps = 10\n[[constraints]]\nop = "velocity"\n'
                     f'agent = 1\nsample = 0\nvelocity = [1.0, 0.0]\n')
    rc, _, err = _cli("apply", scene, "-o", tmp_path / "o.csv")
    line = _one_line(rc, err, "velocity of individual 1 at plane 1", "the graph has one plane")
    assert "plane 0" not in line


# -- unwritable outputs -------------------------------------------------------------------------
@pytest.fixture
def read_only_dir(tmp_path, monkeypatch):
    """A directory nothing can be written into: a read-only tmpfs where we may mount
    one (as root), a mode-555 directory for others, EROFS from the OS otherwise."""
    d = tmp_path / "ro"
    d.mkdir()
    mounted = False
    if os.geteuid() == 0:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro", "tmpfs", str(d)], capture_output=True)
        mounted = r.returncode == 0
        if not mounted:
            import tempfile
            real = tempfile.mkstemp

            def refuse(*a, dir=None, **k):
                if dir is not None and str(dir).startswith(str(d)):
                    raise OSError(errno.EROFS, os.strerror(errno.EROFS))
                return real(*a, dir=dir, **k)
            monkeypatch.setattr(tempfile, "mkstemp", refuse)
    else:
        d.chmod(0o555)
    yield d
    if mounted:
        subprocess.run(["umount", str(d)], check=True)
    else:
        d.chmod(0o755)


def test_review_and_demo_on_a_read_only_filesystem_fail_before_running(tmp_path, read_only_dir):
    scene = _scene(tmp_path)
    rv = tmp_path / "rv.toml"
    rv.write_text(f'[[scenes]]\nfile = "{scene}"\nviews = ["top"]\n')
    t = time.perf_counter()
    rc, _, err = _cli("review", rv, "-o", read_only_dir)
    _one_line(rc, err, str(read_only_dir), "cannot write into the review's output folder")
    rc, _, err = _cli("demo", "-o", read_only_dir)
    _one_line(rc, err, str(read_only_dir), "cannot write into the output folder")
    rc, _, err = _cli("apply", scene, "-o", read_only_dir / "o.csv")
    _one_line(rc, err, "o.csv", "cannot write")
    assert time.perf_counter() - t < 30 and os.listdir(read_only_dir) == []


# -- hostile sizes --------------------------------------------------------------------------------
@pytest.mark.parametrize("dev", ["/dev/zero", "/dev/urandom"])
def test_devices_are_refused_without_reading(dev):
    with pytest.raises(StvizError, match="not a regular file"):
        read_motion(dev, fps=10)


def _sqlite(path, view):
    con = sqlite3.connect(path)
    con.executescript(f"CREATE VIEW trajectory_data AS {view};"
                      "CREATE TABLE metadata(key TEXT, value TEXT); INSERT INTO metadata VALUES('fps','10');")
    con.commit()
    con.close()
    return path


def test_a_recursive_sqlite_view_is_refused_without_running_it(tmp_path):
    never_ends = ("WITH RECURSIVE c(frame) AS (SELECT 0 UNION ALL SELECT frame + 1 FROM c) "
                  "SELECT frame, 1 AS id, 0.0 AS pos_x, 0.0 AS pos_y FROM c")
    db = _sqlite(tmp_path / "rec.sqlite", never_ends)
    assert db.stat().st_size <= 8192
    with pytest.raises(StvizError, match="'trajectory_data' is a view, not a table"):
        read_motion(db, max_rows=5000)
    with read_limits(max_rows=None), pytest.raises(StvizError, match="is a view"):
        load_scene_of(tmp_path, db)          # no row limit: still refused, not run forever
    never_yields = ("WITH RECURSIVE c(frame) AS (SELECT 0 UNION ALL SELECT frame + 1 FROM c) "
                    "SELECT frame, 1 AS id, 0.0 AS pos_x, 0.0 AS pos_y FROM c WHERE frame < 0")
    db = _sqlite(tmp_path / "stall.sqlite", never_yields)
    with pytest.raises(StvizError, match="is a view"):
        read_motion(db, max_rows=100)


def load_scene_of(tmp_path, src):
    p = tmp_path / "of.toml"
    p.write_text(f'[[clips]]\nsource = "{src}"\n')
    return load_scene(p)


def test_a_gzip_bomb_stops_at_the_limits(tmp_path):
    bomb = tmp_path / "bomb.csv.gz"
    with gzip.open(bomb, "wb", compresslevel=9) as f:
        f.write(b"frame,agent,x,y\n")
        for _ in range(64):
            f.write(b"0,1,0,0\n" * (1 << 17))           # 64 MB inflated from ~70 KB
    assert bomb.stat().st_size < 200_000
    with pytest.raises(StvizError, match=r"more than 100000 data rows \(at line 100002\)"):
        read_motion(bomb, fps=10, max_rows=100_000)
    with pytest.raises(StvizError, match="more than 1000000 bytes of decompressed gzip data"):
        read_motion(bomb, fps=10, max_bytes=1_000_000)
    rc, _, err = _cli("apply", bomb, "--fps", "10", "--max-bytes", "2000000", "-o", tmp_path / "o.csv")
    _one_line(rc, err, "--max-bytes")
    rc, _, err = _cli("apply", bomb, "--fps", "10", "--max-rows", "50", "-o", tmp_path / "o.csv")
    _one_line(rc, err, "more than 50 data rows", "--max-rows")
    one_line = tmp_path / "line.csv.gz"
    with gzip.open(one_line, "wb") as f:
        f.write(b"frame,agent,x,y\n" + b"0" * (3 << 20))
    with pytest.raises(StvizError, match="line 2 is longer than 1048576 bytes"):
        read_motion(one_line, fps=10)


def test_no_limit_and_bad_limits(tmp_path):
    p = _csv(tmp_path, "".join(f"{f},1,{f},0\n" for f in range(30)))
    assert read_motion(p, fps=10, max_rows=None).n_frames == 30
    with pytest.raises(StvizError, match="more than 29 data rows"):
        read_motion(p, fps=10, max_rows=29)
    for bad in (0, -1, 2.5, True):
        with pytest.raises(StvizError, match="max_rows must be"):
            read_motion(p, fps=10, max_rows=bad)
    rc, out, err = _cli("apply", p, "--fps", "10", "--max-rows", "0", "-o", tmp_path / "o.csv")
    assert rc == 0, err


def test_progress_is_reported_and_shown_on_stderr(tmp_path, monkeypatch):
    p = _csv(tmp_path, "".join(f"{f},{a},{f},{a}\n" for f in range(200) for a in range(5)))
    seen = []
    read_motion(p, fps=10, progress=lambda *a: seen.append(a))
    assert seen and seen[-1] == (str(p), p.stat().st_size, p.stat().st_size, "bytes")
    from stviz.commands.common import ReadProgress
    monkeypatch.setattr(ReadProgress, "MIN_BYTES", 1)
    rc, _, err = _cli("apply", p, "--fps", "10", "-o", tmp_path / "o.csv")
    assert rc == 0 and f"stviz: reading {p.name}: 100%" in err


def test_large_blocks_read_exactly_as_the_csv_module_reads_them(tmp_path, monkeypatch):
    """The pandas path (blocks >= FAST_BYTES) gives the rows, ids and messages of
    the line-by-line path, on real data and on the awkward cases."""
    import solver.io.csv as csvmod
    cases = {
        "zara.txt": data_file("crowds_zara01.txt").read_text(),
        "students.txt": data_file("students003.txt").read_text(),
        "ids.csv": "frame,agent,x,y\n" + "".join(f"{f},{a},{f * 0.1!r},{f / 3!r}\n"
                                                 for f in range(50) for a in ("007", "7x", "b")),
        "ints.csv": "frame,agent,x,y\n" + "".join(f"{f},{a},{f},{a}\n" for f in range(40) for a in ("007", "+8", "9")),
        "blank.csv": "\n\nframe, agent ,x,y\n\n" + "".join(f"{f}, {a} ,{f},0\r\n\n" for f in range(30) for a in range(3)),
        "bad.csv": "frame,agent,x,y\n" + "".join(f"{f},{a},{f},0\n" for f in range(30) for a in range(3)) + "31,1,NA,0\n",
        "short.csv": "x,y,frame,agent\n" + "".join(f"{f},0,{f},{a}\n" for f in range(30) for a in range(3)) + "1,2,32\n",
        "float_ids.txt": "".join(f"{f}\t{a}.0\t{f}\t0\n" for f in range(30) for a in range(3)),
        "mixed.txt": "".join(f"{f} {a} {f} 0\n" for f in range(30) for a in ("1", "2.5", "x")),
    }

    def outcome(path):
        try:
            m = read_motion(path, fps=10)
        except StvizError as e:
            return str(e)
        return m.positions.tobytes(), m.ids, m.frame0, m.meta["stride"]

    for name, text in cases.items():
        p = tmp_path / name
        p.write_text(text)
        slow = outcome(p)
        monkeypatch.setattr(csvmod, "FAST_BYTES", 1)
        import solver.io.ethucy as eth
        monkeypatch.setattr(eth, "FAST_BYTES", 1)
        fast = outcome(p)
        monkeypatch.undo()
        assert fast == slow, name
