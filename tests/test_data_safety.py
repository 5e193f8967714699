"""Issue 10, data loss and wrong output: no command writes over a file it read,
atomic writes refuse targets that are not regular files, no command reports
success over NaN output, every command expands agent lists the same way, and
a review is validated whole before any of it runs."""
import os
import subprocess
import sys

import numpy as np
import pytest

from solver import Editor, MotionGraph, StvizError
from solver.io import atomic_write_text, read_motion, write_csv
from solver.dev.synth import two_rows

from conftest import data_file

SCENE = """
[scene]
name = "zara safety"
sample_every = 2

[[clips]]
name = "zara"
source = "{src}"
window = [0, 40]

[[edits]]
op = "pin"
agent = [1, 2]
sample = 0

[[edits]]
op = "drag"
agent = "all"
sample = 19
by = [0.5, 0.0]
"""


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "stviz", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCENE.format(src=data_file("crowds_zara01.txt")))
    return p


def _one_line_exit_2(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    errors = [ln for ln in lines if "error:" in ln]
    assert len(errors) == 1 and lines[-1] == errors[0] and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in r.stderr, (w, r.stderr)


def test_apply_refuses_to_write_over_the_scene_file(scene_file):
    before = scene_file.read_bytes()
    r = _cli("apply", str(scene_file), "-o", str(scene_file))
    _one_line_exit_2(r, "refusing to write over a file this command read")
    assert scene_file.read_bytes() == before


def test_apply_refuses_to_write_over_a_source(scene_file, tmp_path):
    src = tmp_path / "zara.txt"
    src.write_bytes(data_file("crowds_zara01.txt").read_bytes())
    scene_file.write_text(SCENE.format(src=src))
    before = src.read_bytes()
    r = _cli("apply", str(scene_file), "-o", str(src))
    _one_line_exit_2(r, "refusing")
    assert src.read_bytes() == before


def test_a_file_read_as_input_is_never_replaced(tmp_path):
    m = two_rows()
    a = tmp_path / "a.csv"
    write_csv(m, a)
    read_motion(a, fps=m.fps)
    other = m.with_(source=None)
    before = a.read_bytes()
    with pytest.raises(StvizError, match="refusing to write over a file this command read"):
        write_csv(other, a)
    with pytest.raises(StvizError, match="refusing"):
        atomic_write_text(a, "x")
    assert a.read_bytes() == before
    # ... but the one file a command rewrites on purpose may be named
    atomic_write_text(a, "frame,agent,x,y\n", replacing=a)
    assert a.read_text() == "frame,agent,x,y\n"


@pytest.mark.parametrize("kind", ["fifo", "directory", "devnull"])
def test_atomic_writes_refuse_targets_that_are_not_regular_files(tmp_path, kind, scene_file):
    if kind == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
    elif kind == "directory":
        target = tmp_path / "adir"
        target.mkdir()
    else:
        target = "/dev/null"
    with pytest.raises(StvizError, match="refusing to write"):
        atomic_write_text(target, "data")
    r = _cli("apply", str(scene_file), "-o", str(target))
    _one_line_exit_2(r, "refusing to write")
    if kind == "devnull":
        import stat
        assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    elif kind == "fifo":
        import stat
        assert stat.S_ISFIFO(os.stat(target).st_mode)


def test_a_fifo_as_source_is_an_error_not_a_hang(tmp_path):
    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)
    with pytest.raises(StvizError, match="not a regular file"):
        read_motion(fifo, fps=10)


def test_relative_to_itself_and_cancelling_terms_are_named_errors():
    g = MotionGraph(two_rows())
    ed = Editor(g)
    a = g.ids[0]
    with pytest.raises(StvizError, match="to itself"):
        ed.constrain_relative(a, a, 1)
    with pytest.raises(StvizError, match="cancel"):
        ed.constrain_linear([(a, 1, 1.0), (a, 1, -1.0)], 0.0)
    ed.constrain_relative(a, g.ids[1], 1)
    with pytest.raises(StvizError, match="given twice"):
        ed.constrain_relative(a, g.ids[1], 1)
    ed.pin(g.ids[2], 0)
    P = ed.solve()
    assert np.isfinite(P[~np.isnan(P)]).all() and ed.constraint_residual() < 1e-9


def test_apply_never_reports_success_over_nan(scene_file, tmp_path):
    scene_file.write_text(SCENE.format(src=data_file("crowds_zara01.txt"))
                          + '\n[[edits]]\nop = "relative"\nagent = 1\nother = 1\nsample = 3\n')
    out = tmp_path / "out.csv"
    r = _cli("apply", str(scene_file), "-o", str(out))
    _one_line_exit_2(r, "constraints[2]", "itself")
    assert not out.exists()


def test_view_and_shot_sessions_expand_agent_lists_like_apply(scene_file):
    from solver.scene.document import load_scene
    from solver.scene.replay import run_scene
    from stviz.session import open_session
    ses = open_session(scene_file)
    ref = run_scene(load_scene(scene_file))
    ed = ses.editor
    # the trailing constraints (a list and "all") are live in the session's editor
    assert len(ed.fixed) >= 2 + len(ses.graph.vid[19][ses.graph.vid[19] >= 0]) - 2
    got = ses.motion().positions
    assert np.array_equal(got, ref.motion.positions, equal_nan=True)


def _review(tmp_path, body):
    rv = tmp_path / "review.toml"
    rv.write_text(body)
    return rv


@pytest.mark.parametrize("body, word", [
    ('[review]\nname = 5\n[[scenes]]\nfile = "{f}"\n', "name"),
    ('[[scenes]]\nfile = "{f}"\nname = 7\n', "name"),
    ('[[scenes]]\nfile = "{f}"\nname = ["a"]\n', "name"),
    ('[[scenes]]\nfile = 5\n', "file"),
    ('[[scenes]]\nfile = "{f}"\nviews = 5\n', "views"),
    ('scenes = [1]\n', "scenes[0]"),
    ('review = 5\n[[scenes]]\nfile = "{f}"\n', "[review]"),
])
def test_a_bad_review_fails_before_anything_is_written(tmp_path, scene_file, body, word):
    rv = _review(tmp_path, body.format(f=scene_file))
    out = tmp_path / "out"
    r = _cli("review", str(rv), "-o", str(out))
    _one_line_exit_2(r, word)
    assert not out.exists()


def test_review_into_an_existing_file_is_an_error(tmp_path, scene_file):
    rv = _review(tmp_path, f'[[scenes]]\nfile = "{scene_file}"\n')
    f = tmp_path / "taken"
    f.write_text("keep")
    r = _cli("review", str(rv), "-o", str(f))
    _one_line_exit_2(r, "folder")
    assert f.read_text() == "keep"


def test_review_names_that_collide_get_distinct_folders(tmp_path, scene_file, rendering):
    from stviz.review import folders, run_review
    assert folders(["a b", "a-b", "a?b", "c"]) == ["a-b", "a-b-2", "a-b-3", "c"]
    rv = _review(tmp_path, '[review]\nsize = [64, 48]\nframes = 0\n'
                 f'[[scenes]]\nfile = "{scene_file}"\nname = "x y"\nviews = ["top"]\n'
                 f'[[scenes]]\nfile = "{scene_file}"\nname = "x/y"\nviews = ["top"]\n'
                 'solver = {{ beta = 0.0 }}\n'.replace("{{", "{").replace("}}", "}"))
    doc = run_review(rv, tmp_path / "out")
    assert (tmp_path / "out" / "x-y" / "top.png").exists()
    assert (tmp_path / "out" / "x-y-2" / "top.png").exists()
    assert len(doc["scenes"]) == 2
