"""solver.io.files: atomic writes leave the old file on failure and no temporary
behind; the never-over-an-input rule holds for every spelling; check_target's
refusals are named; reading takes regular files only."""
import os
import sqlite3

import pytest

from solver.errors import StvizError
from solver.io.files import (atomic_path, atomic_write_bytes, atomic_write_text, check_output,
                             check_readable, check_target, is_input, note_input, progress_chunks,
                             same_file, sqlite_unchanged, writes_within)


def names(d):
    return sorted(p.name for p in d.iterdir())


def test_a_failing_block_leaves_the_old_file_and_no_temporary(tmp_path):
    out = tmp_path / "out.csv"
    out.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(out) as tmp:
            tmp.write_text("half of the new")
            raise RuntimeError("the writer broke")
    assert out.read_text() == "old" and names(tmp_path) == ["out.csv"]
    with atomic_path(out) as tmp:
        assert tmp.parent == tmp_path and tmp != out
        tmp.write_text("new")
        assert out.read_text() == "old"               # not replaced until the block ends
    assert out.read_text() == "new" and names(tmp_path) == ["out.csv"]


def test_atomic_write_keeps_permissions_and_writes_exact_bytes(tmp_path):
    out = tmp_path / "f.txt"
    out.write_text("x")
    os.chmod(out, 0o640)
    atomic_write_text(out, "a\r\nb\n")
    assert out.read_bytes() == b"a\r\nb\n" and (os.stat(out).st_mode & 0o777) == 0o640
    assert atomic_write_bytes(tmp_path / "new.bin", b"\0\1") == tmp_path / "new.bin"
    with pytest.raises(StvizError, match=r"nowhere/f\.txt: cannot write"):
        atomic_write_text(tmp_path / "nowhere" / "f.txt", "x")


def test_no_write_replaces_an_input_however_it_is_spelled(tmp_path):
    src = tmp_path / "scene.toml"
    src.write_text("keep")
    check_readable(src)
    assert is_input(src)
    link = tmp_path / "link.toml"
    link.symlink_to(src)
    hard = tmp_path / "hard.toml"
    os.link(src, hard)
    for p in (src, link, hard, tmp_path / "." / "scene.toml"):
        with pytest.raises(StvizError, match="refusing to write over a file this command read"):
            atomic_write_text(p, "lost")
    assert src.read_text() == "keep"
    atomic_write_text(src, "saved", replacing=src)    # the one input a command may rewrite
    assert src.read_text() == "saved"


def test_writing_through_a_symlink_keeps_the_link(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("a")
    link = tmp_path / "l.txt"
    link.symlink_to(real)
    atomic_write_text(link, "b")
    assert link.is_symlink() and real.read_text() == "b"


def test_check_target_refusals_are_named(tmp_path):
    with pytest.raises(StvizError, match="a directory"):
        check_target(tmp_path)
    with pytest.raises(StvizError, match=r"unknown output format '\.png' \(known: \.csv, \.txt\)"):
        check_target(tmp_path / "a.png", suffixes=[".CSV", ".txt"])
    assert check_target(tmp_path / "a.CSV", suffixes=[".csv"]) == tmp_path / "a.CSV"
    with pytest.raises(StvizError):
        check_target("/dev/stdout")
    ro = tmp_path / "ro.csv"
    ro.write_text("x")
    os.chmod(ro, 0o444)
    with pytest.raises(StvizError, match="read-only"):
        check_target(ro)
    db = tmp_path / "d.sqlite"
    db.write_text("x")
    (tmp_path / "d.sqlite-wal").write_text("")
    with pytest.raises(StvizError, match="d.sqlite-wal beside it"):
        check_target(db)
    other = tmp_path / "data.csv"
    other.write_text("d")
    with pytest.raises(StvizError, match="source data of this motion"):
        check_output(other, source=str(other))
    with pytest.raises(StvizError, match="folder"):
        check_target(tmp_path / "missing" / "x.csv", probe=True)


def test_writes_within_refuses_a_target_outside(tmp_path):
    inside, outside = tmp_path / "in", tmp_path / "out"
    inside.mkdir(), outside.mkdir()
    (inside / "esc").symlink_to(outside / "x.txt")
    with writes_within(inside):
        atomic_write_text(inside / "ok.txt", "fine")
        for p in (outside / "y.txt", inside / "esc", inside / ".." / "out" / "z.txt"):
            with pytest.raises(StvizError):
                atomic_write_text(p, "no")
    assert names(outside) == []
    atomic_write_text(outside / "after.txt", "ok")    # the rule ends with the block


def test_check_readable_takes_regular_files_only(tmp_path):
    with pytest.raises(StvizError, match=r"missing\.csv: no such data file"):
        check_readable(tmp_path / "missing.csv", "data file")
    with pytest.raises(StvizError, match="is a directory"):
        check_readable(tmp_path)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(StvizError, match="not a regular file"):
        check_readable(fifo)


def test_note_input_and_same_file(tmp_path):
    p = tmp_path / "n.txt"
    p.write_text("x")
    assert not is_input(p)
    note_input(p)
    assert is_input(tmp_path / "." / "n.txt")
    assert same_file(p, tmp_path / "." / "n.txt") and not same_file(p, tmp_path / "other")


def test_progress_chunks_cover_the_frames_once():
    calls = []
    ranges = list(progress_chunks(600, lambda d, t: calls.append((d, t)), size=256))
    assert ranges == [(0, 256), (256, 512), (512, 600)]
    assert calls == [(0, 600), (256, 600), (512, 600), (600, 600)]
    assert list(progress_chunks(0)) == []


def test_a_wal_database_is_read_from_a_copy_and_left_unchanged(tmp_path):
    db = tmp_path / "t.sqlite"
    con = sqlite3.connect(db)
    con.execute("pragma journal_mode=wal")
    con.execute("create table t (x)")
    con.execute("insert into t values (1)")
    con.commit()
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with sqlite_unchanged(db) as path:
        assert path != db
        c2 = sqlite3.connect(path)
        assert c2.execute("select x from t").fetchall() == [(1,)]
        c2.close()
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    con.close()
    plain = tmp_path / "plain.sqlite"
    c3 = sqlite3.connect(plain)
    c3.execute("create table t (x)")
    c3.commit()
    c3.close()
    with sqlite_unchanged(plain) as path:
        assert path == plain
