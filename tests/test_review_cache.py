"""stviz/review/cache.py: a finished scene's record, and when it may be reused."""
import os

from stviz.review import cache

HEAD = ((640, 480), (320, 240), 24)


def _scene(tmp_path):
    scene, src = tmp_path / "s.toml", tmp_path / "m.csv"
    scene.write_text("[scene]\n")
    src.write_text("frame,agent,x,y\n")
    return {"file": str(scene)}, [src]


def _finished(tmp_path, entry, sources, files=None):
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    files = files or {"panel.png": b"png bytes"}
    for n, b in files.items():
        (out / n).write_bytes(b)
    k = cache.key(entry, HEAD, sources)
    (out / cache.RECORD).write_text(cache.record(k, sources, {"name": "s", "nan": float("nan")}, files))
    return out


def test_an_unchanged_scene_is_reused_with_its_row(tmp_path):
    entry, sources = _scene(tmp_path)
    out = _finished(tmp_path, entry, sources)
    row = cache.reusable(out, entry, HEAD)
    assert row["name"] == "s" and row["nan"] != row["nan"]          # NaN survives the record


def test_any_changed_input_or_picture_runs_the_scene_again(tmp_path):
    entry, sources = _scene(tmp_path)
    out = _finished(tmp_path, entry, sources)
    os.utime(sources[0], (1, 1))                                     # a date is not a change
    assert cache.reusable(out, entry, HEAD) is not None
    assert cache.reusable(out, entry, ((800, 600), (320, 240), 24)) is None     # another head
    assert cache.reusable(out, {**entry, "threshold": 0.3}, HEAD) is None       # an override
    sources[0].write_text("frame,agent,x,y\n0,1,0,0\n")                         # the source's bytes
    assert cache.reusable(out, entry, HEAD) is None
    out = _finished(tmp_path, entry, sources)
    (out / "panel.png").write_bytes(b"other")                                    # a picture changed
    assert cache.reusable(out, entry, HEAD) is None
    out = _finished(tmp_path, entry, sources)
    (out / "panel.png").unlink()                                                 # or gone
    assert cache.reusable(out, entry, HEAD) is None


def test_a_damaged_or_foreign_record_is_not_trusted(tmp_path):
    entry, sources = _scene(tmp_path)
    out = _finished(tmp_path, entry, sources)
    for text in ("{not json", "[]", '{"layout": 99, "row": {}}', ""):
        (out / cache.RECORD).write_text(text)
        assert cache.reusable(out, entry, HEAD) is None
    out = _finished(tmp_path, entry, sources, {"../escape.png": b"x"})
    assert cache.reusable(out, entry, HEAD) is None                  # names stay in the folder


def test_file_sha_reads_only_regular_files(tmp_path):
    f = tmp_path / "a"
    f.write_bytes(b"abc")
    assert cache.file_sha(f) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    os.mkfifo(tmp_path / "fifo")
    assert cache.file_sha(tmp_path / "fifo") is None and cache.file_sha(tmp_path) is None
    assert cache.file_sha(tmp_path / "missing") is None
    assert cache.key({"file": str(tmp_path / "missing")}, HEAD, []) is None
