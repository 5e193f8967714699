"""Issue 21, data loss: no write of stviz replaces what it did not write.

The one decision is solver.io.files.check_target; these tests run the CLI as a
person does (a subprocess: exit status, one line on stderr) and compare every
file of the temporary tree, byte for byte, before and after."""
import hashlib
import os
import shutil
import sqlite3
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver import StvizError
from solver.io import note_input, read_motion, write_csv, write_jupedsim
from solver.io.files import check_target, open_log, writes_within
from solver.dev.synth import marching_group

ROOT = Path(__file__).resolve().parents[1]

SCENE = """[scene]
name = "safety"
sample_every = 5

[[clips]]
name = "crowd"
source = "data/src.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
sample = 0

[[post]]
op = "collisions"
"""


def cli(*args, cwd, env=None, timeout=120):
    """`stviz ARGS` in a process, as a user runs it: (status, stdout, stderr)."""
    e = dict(os.environ, PYTHONPATH=str(ROOT), **(env or {}))
    r = subprocess.run([sys.executable, "-m", "stviz", *map(str, args)], cwd=cwd, env=e,
                       capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in r.stderr, r.stderr
    return r.returncode, r.stdout, r.stderr


def run(*args, cwd):
    """`stviz ARGS` in this process (fast; the same main() as the console script)."""
    import contextlib
    import io

    from stviz.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(map(str, args)))
        except SystemExit as e:
            rc = e.code
    assert "Traceback" not in err.getvalue(), err.getvalue()
    return rc, out.getvalue(), err.getvalue()


def refused(r, *words):
    rc, out, err = r
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("stviz: error: "), (rc, out, err)
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def tree(root):
    """Every entry under root: its kind and its bytes' hash (links: their target)."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for n in dirs + files:
            p = os.path.join(dirpath, n)
            st = os.lstat(p)
            rel = os.path.relpath(p, root)
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                out[rel] = ("file", hashlib.sha256(Path(p).read_bytes()).hexdigest(), st.st_nlink)
            else:
                out[rel] = ("dir" if stat.S_ISDIR(st.st_mode) else "other",)
    return out


@pytest.fixture
def work(tmp_path):
    """tmp/scene.toml of tmp/data/src.csv (6 people, 41 frames at 10 fps)."""
    (tmp_path / "data").mkdir()
    write_csv(marching_group(6, 41, fps=10, path="arc", spacing=2.0), tmp_path / "data" / "src.csv")
    (tmp_path / "scene.toml").write_text(SCENE)
    return tmp_path


# -- -o: never over an input or a non-regular file, through every spelling ------------------------
def spellings(w):
    """(name, -o value) that all mean an input or something that is no file."""
    src = w / "data" / "src.csv"
    os.link(src, w / "hard.csv")
    (w / "sym.csv").symlink_to(src)
    (w / "cwdlink").symlink_to(w / "data")
    os.mkfifo(w / "fifo.csv")
    (w / "dir.csv").mkdir()
    return [("the scene", w / "scene.toml"), ("the source", src),
            ("a dotted spelling", w / "data" / ".." / "data" / "src.csv"),
            ("a hard link to the source", w / "hard.csv"), ("a symlink to the source", w / "sym.csv"),
            ("through a symlinked folder", w / "cwdlink" / "src.csv"),
            ("a FIFO", w / "fifo.csv"), ("a directory", w / "dir.csv"),
            ("stdout", "/dev/stdout"), ("a process file", "/proc/self/fd/1"), ("/dev/null", "/dev/null")]


@pytest.mark.parametrize("command", ["apply", "export"])
def test_output_is_never_an_input_or_a_non_regular_file(work, command):
    cases = spellings(work)
    before = tree(work)
    for what, out in cases:
        r = run(command, "scene.toml", "-o", out, cwd=work)
        line = refused(r)
        assert "refusing" in line or "unknown output format" in line, (what, line)
        assert tree(work) == before, what


def test_relative_output_through_a_symlinked_cwd_is_the_source(work):
    (work / "data" / "sub").mkdir()
    (work / "in").symlink_to(work / "data" / "sub")
    before = tree(work)
    # in the shell's words ../src.csv from work/in is work/src.csv; for the kernel it is data/src.csv
    refused(cli("apply", work / "scene.toml", "-o", "../src.csv", cwd=work / "in"), "refusing")
    assert tree(work) == before


def test_a_read_only_file_and_a_database_in_use_are_not_replaced(work):
    ro = work / "ro.csv"
    ro.write_text("mine\n")
    ro.chmod(0o444)
    db = work / "live.sqlite"
    db.write_bytes(b"old database")
    (work / "live.sqlite-wal").write_bytes(b"its journal")
    before = tree(work)
    refused(cli("apply", "scene.toml", "-o", ro, cwd=work), "read-only")
    refused(cli("export", "scene.toml", "-o", db, cwd=work), "live.sqlite-wal")
    assert tree(work) == before


def test_a_file_in_the_scenes_data_folder_that_is_not_an_input_may_be_written(work):
    other = work / "data" / "other.csv"
    other.write_text("frame,agent,x,y\n")
    rc, out, err = cli("apply", "scene.toml", "-o", other, cwd=work)
    assert rc == 0, err
    assert read_motion(other, fps=10).n_agents == 6        # replaced, as -o asked


# -- outputs checked before anything is read or solved -------------------------------------------
BROKEN = """[scene]
name = "broken"
[[clips]]
source = "data/missing.csv"
"""


@pytest.fixture
def ro_dir(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() == 0:
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro", "tmpfs", str(d)]).returncode:
            pytest.skip("cannot mount a read-only tmpfs")
        yield d
        subprocess.run(["umount", "-l", str(d)], check=True)
    else:
        d.chmod(0o555)
        yield d
        d.chmod(0o755)


@pytest.mark.parametrize("command, out, words", [
    ("apply", "out.xyz", ["unknown output format '.xyz'"]),
    ("apply", "nowhere/out.csv", ["nowhere", "does not exist"]),
    ("apply", "data/src.csv/out.csv", ["Not a directory"]),
    ("export", "out.obj", ["unknown output format '.obj'"]),
    ("export", "nowhere/out.csv", ["does not exist"]),
    ("shot", "out.jpg", ["unknown shot format '.jpg'"]),
    ("shot", "nowhere/x.png", ["does not exist"]),
    ("movie", "out.avi", ["a movie is"]),
    ("movie", "nowhere/x.gif", ["does not exist"]),
])
def test_a_bad_output_is_named_before_the_scene_is_read(work, command, out, words):
    """The scene cannot even be read: the error being the output's shows the order."""
    (work / "broken.toml").write_text(BROKEN)
    before = tree(work)
    refused(run(command, "broken.toml", "-o", out, cwd=work), *words)
    assert tree(work) == before


def test_a_read_only_output_folder_fails_every_command_first(work, ro_dir):
    (work / "broken.toml").write_text(BROKEN)
    rv = work / "rv.toml"
    rv.write_text('[[scenes]]\nfile = "scene.toml"\nviews = ["top"]\n')
    for args in (["apply", "broken.toml", "-o", ro_dir / "o.csv"],
                 ["export", "broken.toml", "-o", ro_dir / "o.usda"],
                 ["shot", "broken.toml", "-o", ro_dir / "o.png"],
                 ["movie", "broken.toml", "-o", ro_dir / "o.gif"],
                 ["bench", "--quick", "-o", ro_dir / "b.json"],
                 ["demo", "-o", ro_dir],
                 ["review", rv, "-o", ro_dir]):
        refused(run(*args, cwd=work), "cannot write")
    assert os.listdir(ro_dir) == []
    refused(cli("apply", "broken.toml", "-o", ro_dir / "o.csv", cwd=work), "Read-only file system")


def test_apply_checks_the_sources_before_solving(work, monkeypatch):
    """-o a source of a TOML scene is refused once the scene is read, before the
    constraints are solved (Session.open(outputs=...))."""
    from solver.scene import replay
    from stviz.session import Session
    solved = []
    real = replay.edit_stage
    monkeypatch.setattr("stviz.app.session.edit_stage", lambda *a, **k: solved.append(1) or real(*a, **k))
    with pytest.raises(StvizError, match="refusing to write over a file this command read"):
        Session.open(work / "scene.toml", outputs=[work / "data" / "src.csv"])
    assert solved == []


# -- a printed path is one line ------------------------------------------------------------------
def test_a_newline_in_a_file_name_is_escaped_where_it_is_printed(work):
    name = "two\nlines.csv"
    rc, out, err = cli("apply", "scene.toml", "-o", name, cwd=work)
    assert rc == 0, err
    assert out.count("\n") == 1 and "two\\nlines.csv" in out, out
    assert (work / name).is_file()
    rc, out, err = cli("export", "scene.toml", "-o", "a\x1b[31mred.csv", cwd=work)
    assert rc == 0 and "\x1b" not in out and "\\x1b" in out, out


# -- --trace ------------------------------------------------------------------------------------
NO_DISPLAY = {"DISPLAY": "", "WAYLAND_DISPLAY": ""}


@pytest.mark.parametrize("target, words", [
    ("data/src.csv", ["not a trace file of stviz"]),
    ("scene.toml", ["refusing"]),
    ("dir", ["directory"]),
    ("fifo", ["not a regular file"]),
    ("/dev/stdout", ["device or process file"]),
    ("hard.jsonl", ["hard link"]),
    ("notes.txt", ["not a trace file of stviz"]),
    ("nowhere/t.jsonl", ["does not exist"]),
])
def test_trace_is_refused_before_the_window_opens(work, target, words, monkeypatch):
    (work / "dir").mkdir()
    os.mkfifo(work / "fifo")
    (work / "old.jsonl").write_text('{"event": "ready", "wall_event": 1}\n')
    os.link(work / "old.jsonl", work / "hard.jsonl")
    (work / "notes.txt").write_text("my notes\n")
    before = tree(work)
    # no display at all: the trace is refused first, the window never tried
    for k, v in NO_DISPLAY.items():
        monkeypatch.setenv(k, v)
    refused(run("view", "scene.toml", "--trace", target, cwd=work), "trace file", *words)
    assert tree(work) == before


def test_trace_over_the_source_is_refused_by_a_real_process(work):
    before = tree(work)
    refused(cli("view", "data/src.csv", "--fps", "10", "--trace", "data/src.csv", cwd=work,
                env=NO_DISPLAY, timeout=30), "trace file")
    assert tree(work) == before


def test_trace_is_created_or_continues_a_previous_trace_and_nothing_else(tmp_path):
    from stviz.view import open_trace
    new = tmp_path / "t.jsonl"
    assert open_trace(new, check_only=True) is None and not new.exists()
    with open_trace(new) as fh:
        fh.write('{"event": "ready"}\n')
    with open_trace(new) as fh:                       # a previous trace: appended to
        fh.write('{"event": "key s"}\n')
    assert new.read_text() == '{"event": "ready"}\n{"event": "key s"}\n'
    empty = tmp_path / "empty"
    empty.touch()
    open_trace(empty).close()
    # a trace-looking file that is an input (the registry), by any spelling
    note_input(new)
    with pytest.raises(StvizError, match="refusing"):
        open_trace(tmp_path / "." / "t.jsonl")


def test_open_log_checks_the_file_it_opened(tmp_path):
    """A FIFO swapped in after the check: the open never blocks and writes nothing."""
    p = tmp_path / "log"
    os.mkfifo(p)
    with pytest.raises(StvizError, match="not a regular file"):
        open_log(p, lambda head: True)


# -- SQLite inputs are read without changing them -------------------------------------------------
def _crashed_wal(tmp_path):
    """A JuPedSim file whose last 11 frames are only in its -wal (a run that was
    killed: the db, -wal and -shm as it left them), and the full motion."""
    m = marching_group(5, 41, fps=10, path="line", spacing=2.0)
    live = tmp_path / "live"
    live.mkdir()
    db = live / "run.sqlite"
    write_jupedsim(m.window(0, 30), db)
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA journal_mode=WAL").fetchone()[0] == "wal"
    con.execute("PRAGMA wal_autocheckpoint=0")
    f, n = np.nonzero(m.present[30:])
    f = f + 30
    con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, 1.0, 0.0)",
                    zip(f.tolist(), [int(m.ids[k]) for k in n], m.positions[f, n, 0].tolist(),
                        m.positions[f, n, 1].tolist()))
    con.executemany("INSERT INTO frame_data SELECT ?, hash FROM geometry", [(i,) for i in range(30, 41)])
    con.commit()
    crash = tmp_path / "crash"
    crash.mkdir()
    for tail in ("", "-wal", "-shm"):
        shutil.copyfile(f"{db}{tail}", crash / f"run.sqlite{tail}")
    con.close()
    assert (crash / "run.sqlite-wal").stat().st_size > 0
    return crash / "run.sqlite", m


def test_reading_a_wal_mode_database_changes_nothing_and_sees_the_wal(tmp_path):
    db, m = _crashed_wal(tmp_path)
    before = tree(db.parent)
    got = read_motion(db)
    assert tree(db.parent) == before                  # db, -wal, -shm: the same bytes, all there
    assert got.n_frames == 41                         # the 11 frames only in the WAL included
    np.testing.assert_allclose(got.positions, m.positions, atol=1e-12)


def test_the_cli_reads_a_wal_mode_database_without_changing_it(tmp_path):
    db, m = _crashed_wal(tmp_path)
    before = tree(db.parent)
    rc, out, err = cli("export", db, "-o", tmp_path / "out.csv", "--sample-every", "10", cwd=tmp_path)
    assert rc == 0, err
    assert tree(db.parent) == before
    assert read_motion(tmp_path / "out.csv", fps=10).n_frames == 41


def test_reading_a_rollback_mode_database_writes_nothing_beside_it(tmp_path):
    m = marching_group(4, 21, fps=10, path="line", spacing=2.0)
    db = tmp_path / "d" / "run.sqlite"
    db.parent.mkdir()
    write_jupedsim(m, db)
    before = tree(db.parent)
    assert read_motion(db).n_frames == 21
    assert tree(db.parent) == before


def test_a_hot_journal_is_rolled_back_in_a_copy_not_in_the_input(tmp_path):
    m = marching_group(4, 21, fps=10, path="line", spacing=2.0)
    live = tmp_path / "live"
    live.mkdir()
    db = live / "run.sqlite"
    write_jupedsim(m, db)
    con = sqlite3.connect(db, isolation_level=None)
    con.execute("PRAGMA journal_mode=DELETE")
    con.execute("PRAGMA cache_size=1")                # spill the change into the file at once
    con.execute("BEGIN")
    con.execute("UPDATE trajectory_data SET pos_x = pos_x + 1000")
    con.executemany("INSERT INTO metadata VALUES(?, ?)", [(f"pad{i}", "x" * 900) for i in range(200)])
    crash = tmp_path / "crash"
    crash.mkdir()
    assert (live / "run.sqlite-journal").exists()
    for tail in ("", "-journal"):
        shutil.copyfile(f"{db}{tail}", crash / f"run.sqlite{tail}")
    con.execute("ROLLBACK")
    con.close()
    before = tree(crash)
    got = read_motion(crash / "run.sqlite")
    assert tree(crash) == before                      # the hot journal is still there, unplayed
    np.testing.assert_allclose(got.positions, m.positions, atol=1e-12)   # the committed state


# -- a review writes only inside its output folder ------------------------------------------------
@pytest.fixture
def review(work):
    rv = work / "rv.toml"
    rv.write_text('[review]\nframes = 0\n[[scenes]]\nfile = "scene.toml"\nviews = ["top"]\n'
                  'animation = false\n')
    outside = work.parent / f"{work.name}-outside"
    outside.mkdir()
    (outside / "keep.png").write_bytes(b"not yours")
    return rv, work / "out", outside


def _escapes(review, plant):
    rv, out, outside = review
    out.mkdir()
    plant(out, outside)
    before, before_out = tree(outside), tree(out)
    refused(cli("review", rv, "-o", out, cwd=rv.parent), "outside the output folder")
    assert tree(outside) == before and tree(out) == before_out


def test_a_scene_folder_linked_outside_is_refused(review):
    _escapes(review, lambda out, outside: (out / "safety").symlink_to(outside))


def test_a_picture_linked_outside_is_refused(review):
    def plant(out, outside):
        (out / "safety").mkdir()
        (out / "safety" / "top.png").symlink_to(outside / "keep.png")
    _escapes(review, plant)


def test_the_report_linked_outside_is_refused(review):
    _escapes(review, lambda out, outside: (out / "report.html").symlink_to(outside / "keep.png"))


def test_a_dangling_link_leading_outside_is_refused(review):
    _escapes(review, lambda out, outside: (out / "metrics.json").symlink_to(outside / "new.json"))


def test_review_scene_folder_cannot_climb_out(work, tmp_path):
    from stviz.review import review_scene
    out = work / "out"
    out.mkdir()
    with pytest.raises(StvizError, match="outside the output folder"):
        review_scene({"file": work / "scene.toml", "views": ["top"]}, out, folder="../escaped")
    assert not (work / "escaped").exists()


def test_writes_within_allows_links_that_stay_inside(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with writes_within(tmp_path):
        assert check_target(tmp_path / "b" / "x.png") == tmp_path / "b" / "x.png"
        with pytest.raises(StvizError, match="outside"):
            check_target(tmp_path / "b" / ".." / ".." / "x.png")
    check_target(tmp_path / ".." / "x.png")          # no confinement outside the block


def test_a_scene_name_with_dots_and_slashes_stays_inside(work, rendering):
    rv = work / "rv.toml"
    rv.write_text('[review]\nframes = 0\n[[scenes]]\nfile = "scene.toml"\nname = "../../up"\n'
                  'views = ["top"]\nanimation = false\n')
    keep = work.parent / f"{work.name}-keep.html"
    keep.write_text("not yours")
    (work / "out").mkdir()
    os.link(keep, work / "out" / "report.html")      # a hard link: replaced, never written through
    outside = tree(work.parent)
    rc, out, err = cli("review", rv, "-o", "out", "--no-fail", cwd=work)
    assert rc == 0, err
    new = set(tree(work.parent)) - set(outside)
    assert new and all(p.startswith(f"{work.name}{os.sep}out") for p in new), new
    assert keep.read_text() == "not yours" and keep.stat().st_nlink == 1
    assert "<html" in (work / "out" / "report.html").read_text().lower()


# -- a trajectory file's edits are never dropped without a word -----------------------------------
def _save_edits(source, where):
    """Open `source` with cwd `where`, pin and drag, save (./NAME.scene.toml)."""
    from stviz.session import Session
    old = os.getcwd()
    os.chdir(where)
    try:
        ses = Session.open(source, fps=10)
        g = ses.graph
        ses.set_constraints([("pin", int(v), None) for v in g.vid[0][g.vid[0] >= 0]])
        v = int(g.vid[-1, 2])
        ses.end_drag({v: g.pos[v] + 3j})
        return ses.save(), ses.motion()
    finally:
        os.chdir(old)


@pytest.mark.parametrize("command", ["apply", "export"])
def test_edits_saved_beside_the_source_are_applied_from_anywhere(work, command):
    src = work / "data" / "src.csv"
    saved, edited = _save_edits(src, src.parent)
    assert saved == src.parent / "src.scene.toml"
    elsewhere = work / "elsewhere"
    elsewhere.mkdir()
    rc, out, err = cli(command, src, "--fps", "10", "-o", "out.csv", cwd=elsewhere)
    assert rc == 0 and "continuing the scene saved in" in err and str(saved) in err, err
    got = read_motion(elsewhere / "out.csv", fps=10)
    np.testing.assert_allclose(got.positions, edited.positions, atol=1e-6)


@pytest.mark.parametrize("command", ["apply", "export"])
def test_edits_saved_in_another_folder_are_named_not_dropped_silently(work, command):
    src = work / "data" / "src.csv"
    a, b = work / "a", work / "b"
    a.mkdir(), b.mkdir()
    saved, _ = _save_edits(src, a)
    rc, out, err = cli(command, src, "--fps", "10", "-o", "out.csv", cwd=b)
    assert rc == 0 and str(saved) in err and "not applied" in err, err


def test_no_record_is_kept_when_the_state_folder_is_off(work, monkeypatch):
    monkeypatch.setenv("STVIZ_STATE_DIR", "")
    src = work / "data" / "src.csv"
    (work / "a").mkdir()
    _save_edits(src, work / "a")
    from stviz.paths import recorded_scenes
    assert recorded_scenes(src) == []


def test_a_new_window_never_replaces_the_saved_scene(work, monkeypatch):
    from stviz.session import Session
    src = work / "data" / "src.csv"
    saved, _ = _save_edits(src, work)
    before = saved.read_bytes()
    monkeypatch.chdir(work)
    ses = Session.open(src, fps=10, window="0:20")
    assert any("not applied" in m and "--window" in m for m in ses.messages)
    ses.set_constraints([("pin", 0, None)])
    with pytest.raises(StvizError, match="not replacing it"):
        ses.save()
    assert saved.read_bytes() == before
    out = ses.save(work / "other.scene.toml")         # a path given: written
    assert out.exists() and saved.read_bytes() == before
    ses.set_constraints([("pin", 1, None)])
    assert ses.save() == out                           # and saved again into it


# -- neighbouring cases -----------------------------------------------------------------------------
def test_a_long_output_name_is_refused_first_or_written(work):
    """A name at the file system's limit: the temporary file beside it must still fit."""
    at_limit = "x" * 251 + ".csv"                     # 255 bytes
    rc, out, err = run("apply", "scene.toml", "-o", at_limit, cwd=work)
    assert rc == 0 and (work / at_limit).is_file(), err
    refused(run("apply", "scene.toml", "-o", "y" * 252 + ".csv", cwd=work), "long")


def test_save_as_is_checked_like_an_output_before_the_window(work):
    before = tree(work)
    refused(run("view", "data/src.csv", "--fps", "10", "--save-as", "data/src.csv", cwd=work),
            "refusing")
    refused(run("view", "scene.toml", "--save-as", "nowhere/s.toml", cwd=work), "does not exist")
    refused(run("view", "scene.toml", "--save-as", "s.csv", cwd=work), "unknown scene file format")
    assert tree(work) == before


def test_an_input_named_with_bytes_that_are_not_utf8_is_shown_escaped(work):
    name = os.fsdecode(b"out\xff\n.csv")
    rc, out, err = run("apply", "scene.toml", "-o", name, cwd=work)
    assert rc == 0 and out.count("\n") == 1 and "\\udcff\\n.csv" in out, out


def test_shot_and_movie_continue_the_same_saved_edits(work, rendering):
    src = work / "data" / "src.csv"
    saved, _ = _save_edits(src, src.parent)
    elsewhere = work / "elsewhere"
    elsewhere.mkdir()
    for args in (["shot", src, "--fps", "10", "-o", "s.png", "--size", "160x120"],
                 ["movie", src, "--fps", "10", "-o", "m.gif", "--size", "96x64", "--duration", "0.5",
                  "--rate", "4"]):
        rc, out, err = cli(*args, cwd=elsewhere)
        assert rc == 0 and f"continuing the scene saved in {saved}" in err, err


def test_a_wal_mode_database_on_a_read_only_file_system_is_read(tmp_path):
    """Read in place, SQLite would need to create -wal and -shm beside it."""
    if os.geteuid() != 0:
        pytest.skip("needs root to mount a file system")
    d = tmp_path / "ro"
    d.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "tmpfs", str(d)]).returncode:
        pytest.skip("cannot mount a tmpfs")
    try:
        m = marching_group(4, 21, fps=10, path="line", spacing=2.0)
        write_jupedsim(m, d / "run.sqlite")
        con = sqlite3.connect(d / "run.sqlite")
        con.execute("PRAGMA journal_mode=WAL")
        con.close()                                   # clean: no -wal left, the header says WAL
        assert not (d / "run.sqlite-wal").exists()
        subprocess.run(["mount", "-o", "remount,ro", str(d)], check=True)
        before = tree(d)
        assert read_motion(d / "run.sqlite").n_frames == 21
        assert tree(d) == before
    finally:
        subprocess.run(["umount", "-l", str(d)], check=True)
