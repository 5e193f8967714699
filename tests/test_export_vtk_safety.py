"""VTK exports never lose data: the .vtm / .pvd index and its blocks are replaced
as one step (our own versioned folder NAME.vtm.d/v-*/ plus one index rename),
a folder stviz did not make is never touched, and a full disk or a kill leaves
the previous export readable and unchanged."""
import hashlib
import os
import random
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROOT
from solver.errors import StvizError
from solver.graph import MotionGraph
from solver.io import read_motion
from solver.motion import Motion
from stviz.cli import main

pv = pytest.importorskip("pyvista")

from stviz import vtk_files  # noqa: E402
from stviz.vtk_export import spacetime_meshes, write_pvd, write_vtk  # noqa: E402

TRUTH = ROOT / "tests" / "data" / "pedpy_formats" / "truth.csv"


@pytest.fixture(scope="module")
def meshes():
    return spacetime_meshes(MotionGraph(read_motion(TRUTH, fps=10), sample_every=5))


@pytest.fixture(scope="module")
def other_meshes():
    m = read_motion(TRUTH, fps=10)
    return spacetime_meshes(MotionGraph(m, sample_every=5), MotionGraph(m, sample_every=5).pos + 2.0)


def tree(root):
    """relative path -> sha256 of every file under root (and '<dir>' for folders)."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for d in dirs:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "<dir>"
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return out


def versions(index):
    d = index.with_name(index.name + ".d")
    return sorted(p.name for p in d.iterdir() if p.name.startswith("v-")) if d.exists() else []


def assert_same_multiblock(path, meshes):
    mb = pv.read(path)
    assert list(mb.keys()) == list(meshes)
    for name, m in meshes.items():
        assert np.array_equal(np.asarray(mb[name].points), np.asarray(m.points))
        for k in m.point_data:
            assert np.array_equal(mb[name].point_data[k], m.point_data[k]), (name, k)


def scene_in(folder):
    """folder/scene.toml playing folder/truth.csv; returns the scene path."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(TRUTH, folder / "truth.csv")
    (folder / "scene.toml").write_text('[scene]\nsample_every = 5\n\n[[clips]]\nname = "t"\n'
                                       'source = "truth.csv"\nfps = 10\n')
    return folder / "scene.toml"


# -- folders that are not ours -------------------------------------------------------------

def test_a_user_folder_named_like_the_export_is_untouched(tmp_path, monkeypatch):
    """-o res.vtm once replaced the folder res/ (a thesis was lost)."""
    monkeypatch.chdir(tmp_path)
    scene = scene_in(tmp_path / "s")
    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "thesis.tex").write_text("\\chapter{years of work}\n")
    before = tree(tmp_path / "res")
    assert main(["export", str(scene), "-o", "res.vtm"]) == 0
    assert tree(tmp_path / "res") == before
    assert pv.read(tmp_path / "res.vtm")["vertices"].n_points > 0


def test_a_folder_holding_the_scenes_source_is_untouched(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = scene_in(tmp_path / "data")
    before = tree(tmp_path / "data")
    assert main(["export", str(scene), "-o", "data.vtm"]) == 0
    assert main(["export", str(scene), "-o", "data.vtm"]) == 0
    assert tree(tmp_path / "data") == before


def test_exporting_next_to_the_working_folder_keeps_it(tmp_path, monkeypatch):
    """-o ../here.vtm run from inside here/ once replaced the scene and its source."""
    scene = scene_in(tmp_path / "here")
    monkeypatch.chdir(tmp_path / "here")
    before = tree(tmp_path / "here")
    assert main(["export", "scene.toml", "-o", "../here.vtm"]) == 0
    assert main(["export", "scene.toml", "-o", "../here.vtp"]) == 0
    assert tree(tmp_path / "here") == before
    assert (tmp_path / "here.vtm").is_file() and scene.is_file()


def test_a_symlinked_output_folder_keeps_its_target_and_leaves_nothing_behind(tmp_path, meshes):
    real = tmp_path / "real"
    real.mkdir()
    (real / "notes.txt").write_text("keep me")
    (tmp_path / "out").symlink_to(real)
    for _ in range(2):
        write_vtk(meshes, tmp_path / "out" / "x.vtm")
    assert (tmp_path / "out").is_symlink() and (real / "notes.txt").read_text() == "keep me"
    assert sorted(p.name for p in real.iterdir()) == ["notes.txt", "x.vtm", "x.vtm.d"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "real"]    # no .out.*.old
    assert_same_multiblock(tmp_path / "out" / "x.vtm", meshes)


def test_a_symlink_named_like_the_export_keeps_its_folder(tmp_path, meshes, other_meshes):
    """-o out.vtm with out -> real/: once real/ was replaced and a .out.*.old left."""
    real = tmp_path / "real"
    real.mkdir()
    (real / "data.csv").write_text("frame,agent,x,y\n")
    (tmp_path / "out").symlink_to(real)
    before = tree(real)
    write_vtk(meshes, tmp_path / "out.vtm")
    write_vtk(other_meshes, tmp_path / "out.vtm")
    assert tree(real) == before and (tmp_path / "out").is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "out.vtm", "out.vtm.d", "real"]
    assert_same_multiblock(tmp_path / "out.vtm", other_meshes)


def test_the_output_named_as_a_symlink_keeps_the_link(tmp_path, meshes):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "link.vtm").symlink_to(tmp_path / "elsewhere" / "x.vtm")
    write_vtk(meshes, tmp_path / "link.vtm")
    assert (tmp_path / "link.vtm").is_symlink()
    assert sorted(p.name for p in (tmp_path / "elsewhere").iterdir()) == ["x.vtm", "x.vtm.d"]
    assert_same_multiblock(tmp_path / "link.vtm", meshes)


@pytest.mark.parametrize("kind", ["file", "folder", "symlink"])
def test_a_block_folder_name_stviz_did_not_make_is_refused(tmp_path, meshes, kind):
    d = tmp_path / "x.vtm.d"
    if kind == "file":
        d.write_text("mine")
    elif kind == "folder":
        d.mkdir()
        (d / "v-1").mkdir()
        (d / "v-1" / "data.txt").write_text("mine")
    else:
        (tmp_path / "t").mkdir()
        write_vtk(meshes, tmp_path / "t" / "y.vtm")          # a real stviz folder, behind a link
        d.symlink_to(tmp_path / "t" / "y.vtm.d")
    before = tree(tmp_path)
    with pytest.raises(StvizError, match=r"x\.vtm\.d.*(not made by stviz|not a folder|symbolic link)"):
        write_vtk(meshes, tmp_path / "x.vtm")
    assert tree(tmp_path) == before


def test_a_taken_block_folder_is_refused_before_the_replay(tmp_path, monkeypatch, capsys):
    from stviz.session import Session
    monkeypatch.chdir(tmp_path)
    scene = scene_in(tmp_path / "s")
    (tmp_path / "o.pvd.d").mkdir()
    replays = []
    monkeypatch.setattr(Session, "open", lambda *a, **k: replays.append(1))
    assert main(["export", str(scene), "-o", "o.pvd"]) == 2
    assert "o.pvd.d: exists and was not made by stviz" in capsys.readouterr().err
    assert replays == [] and list((tmp_path / "o.pvd.d").iterdir()) == []


def test_a_folder_named_as_the_output_is_refused_and_kept(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scene = scene_in(tmp_path / "s")
    for name in ("res.vtm", "res.vtp", "res.pvd"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "a.txt").write_text("x")
    before = tree(tmp_path)
    for name in ("res.vtm", "res.vtp", "res.pvd", "s/"):
        assert main(["export", str(scene), "-o", name]) == 2
    assert tree(tmp_path) == before
    err = capsys.readouterr().err
    assert "res.vtm: refusing to write: a directory" in err and "Traceback" not in err


def test_an_old_layout_block_folder_is_left_alone(tmp_path, meshes):
    """NAME/ (VTK's own layout, and older stviz) may be anything: never removed."""
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "x_0.vtp").write_text("old or someone's")
    write_vtk(meshes, tmp_path / "x.vtm")
    assert (tmp_path / "x" / "x_0.vtp").read_text() == "old or someone's"


def test_a_user_file_inside_our_folder_is_kept(tmp_path, meshes, other_meshes):
    write_vtk(meshes, tmp_path / "x.vtm")
    (tmp_path / "x.vtm.d" / "README").write_text("mine")
    (tmp_path / "x.vtm.d" / "v-mine").mkdir()                 # no marker: not ours
    (tmp_path / "x.vtm.d" / "v-mine" / "a.vtp").write_text("mine")
    write_vtk(other_meshes, tmp_path / "x.vtm")
    assert (tmp_path / "x.vtm.d" / "README").read_text() == "mine"
    assert (tmp_path / "x.vtm.d" / "v-mine" / "a.vtp").read_text() == "mine"
    assert len(versions(tmp_path / "x.vtm")) == 2             # v-mine and the new one
    assert_same_multiblock(tmp_path / "x.vtm", other_meshes)


# -- replacing ---------------------------------------------------------------------------

def test_exporting_twice_keeps_only_the_new_block_folder(tmp_path, meshes, other_meshes):
    write_vtk(meshes, tmp_path / "x.vtm")
    first = versions(tmp_path / "x.vtm")
    write_vtk(other_meshes, tmp_path / "x.vtm")
    second = versions(tmp_path / "x.vtm")
    assert len(first) == len(second) == 1 and first != second
    assert_same_multiblock(tmp_path / "x.vtm", other_meshes)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.vtm", "x.vtm.d"]


def test_the_pvd_is_replaced_the_same_way(tmp_path):
    m = read_motion(TRUTH, fps=10)
    write_pvd(m, tmp_path / "x.pvd")
    write_pvd(Motion(m.positions + 1.0, m.ids, m.fps, m.frame0), tmp_path / "x.pvd")
    assert len(versions(tmp_path / "x.pvd")) == 1
    r = pv.get_reader(tmp_path / "x.pvd")
    r.set_active_time_point(0)
    got = r.read()[0]
    f0 = m.present[0]
    assert np.allclose(np.asarray(got.points)[:, :2], m.positions[0, f0] + 1.0)


def _fork(fn):
    """Run fn() in a forked child (exit 0 on success, 1 on an error); returns the pid."""
    pid = os.fork()
    if pid == 0:
        try:
            fn()
            code = 0
        except BaseException:
            code = 1
        os._exit(code)
    return pid


def test_concurrent_exports_leave_one_readable_export(tmp_path, meshes, other_meshes):
    pids = [_fork(lambda k=k: [write_vtk(meshes if (k + j) % 2 else other_meshes, tmp_path / "x.vtm")
                               for j in range(5)]) for k in range(4)]
    codes = [os.waitpid(p, 0)[1] for p in pids]
    assert codes == [0, 0, 0, 0]
    assert len(versions(tmp_path / "x.vtm")) == 1
    mb = pv.read(tmp_path / "x.vtm")
    assert list(mb.keys()) == list(meshes)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.vtm", "x.vtm.d"]


# -- kills -------------------------------------------------------------------------------

def _killed_at(step, path, data):
    def run():
        os.environ[vtk_files.KILL_HOOK] = step
        write_vtk(data, path)
    pid = _fork(run)
    return os.waitpid(pid, 0)[1]


@pytest.mark.parametrize("step", ["block", "before-index", "index-written", "after-index", "cleanup"])
def test_a_kill_at_any_step_leaves_a_readable_export(tmp_path, meshes, other_meshes, step):
    path = tmp_path / "x.vtm"
    write_vtk(meshes, path)
    status = _killed_at(step, path, other_meshes)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    # the old export, whole, until the new index is in place; then the new one, whole
    assert_same_multiblock(path, other_meshes if step in ("after-index", "cleanup") else meshes)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.vtm", "x.vtm.d"]
    write_vtk(other_meshes, path)                      # the next export clears what was left
    assert len(versions(path)) == 1
    assert_same_multiblock(path, other_meshes)


def test_kills_at_random_moments_leave_the_old_or_the_new_time_series(tmp_path):
    m = read_motion(TRUTH, fps=10)
    old = m
    new = Motion(m.positions + 5.0, m.ids, m.fps, m.frame0)
    path = tmp_path / "x.pvd"
    write_pvd(old, path)
    rng = random.Random(7)
    for _ in range(12):
        pid = _fork(lambda: write_pvd(new, path))
        time.sleep(rng.uniform(0, 0.05))
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        r = pv.get_reader(path)
        assert len(r.time_values) == m.n_frames
        r.set_active_time_point(m.n_frames - 1)
        last = np.asarray(r.read()[0].points)[:, :2]
        r.set_active_time_point(0)
        first = np.asarray(r.read()[0].points)[:, :2]
        pres0, pres1 = m.present[0], m.present[-1]
        is_old = np.allclose(first, old.positions[0, pres0]) and np.allclose(last, old.positions[-1, pres1])
        is_new = np.allclose(first, new.positions[0, pres0]) and np.allclose(last, new.positions[-1, pres1])
        assert is_old or is_new
        assert sorted(p.name for p in tmp_path.iterdir()) == ["x.pvd", "x.pvd.d"]
    write_pvd(new, path)
    assert len(versions(path)) == 1


# -- full disks --------------------------------------------------------------------------

@pytest.fixture
def tiny_disk(tmp_path):
    d = tmp_path / "disk"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=400k", "tmpfs", str(d)],
                       capture_output=True)
    if r.returncode:
        pytest.skip("cannot mount a tmpfs here")
    yield d
    subprocess.run(["umount", "-l", str(d)], check=False)


def fill(disk, leave):
    """Fill the disk but ``leave`` bytes (about: tmpfs counts whole pages)."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as fh:
        try:
            fh.write(b"\0" * max(free - leave, 0))
            fh.flush()
        except OSError:
            pass


@pytest.mark.parametrize("leave", [0, 8 << 10, 40 << 10])
def test_a_full_disk_keeps_the_previous_vtm(tiny_disk, meshes, other_meshes, leave):
    path = tiny_disk / "x.vtm"
    write_vtk(meshes, path)
    fill(tiny_disk, leave)
    before = tree(tiny_disk)
    with pytest.raises(StvizError, match=r"cannot write.*No space left"):
        write_vtk(other_meshes, path)
    assert tree(tiny_disk) == before                   # nothing half-written left behind
    assert_same_multiblock(path, meshes)
    (tiny_disk / "filler").unlink()
    write_vtk(other_meshes, path)
    assert_same_multiblock(path, other_meshes)
    assert len(versions(path)) == 1


@pytest.mark.parametrize("leave", [0, 4 << 10])
def test_a_full_disk_keeps_the_previous_vtp_and_pvd(tiny_disk, meshes, other_meshes, leave):
    write_vtk(meshes, tiny_disk / "x.vtp")
    m = read_motion(TRUTH, fps=10)
    write_pvd(m, tiny_disk / "x.pvd")
    fill(tiny_disk, leave)
    before = tree(tiny_disk)
    with pytest.raises(StvizError, match="No space left"):
        write_vtk(other_meshes, tiny_disk / "x.vtp")
    with pytest.raises(StvizError, match="No space left"):
        write_pvd(Motion(np.repeat(m.positions, 20, axis=0), m.ids, m.fps), tiny_disk / "x.pvd")
    assert tree(tiny_disk) == before
    assert pv.read(tiny_disk / "x.vtp").n_points == sum(x.n_points for x in meshes.values())


def test_export_on_a_full_disk_exits_2_in_one_line(tiny_disk, capsys):
    scene = scene_in(tiny_disk / "s")
    assert main(["export", str(scene), "-q", "-o", str(tiny_disk / "o.vtm")]) == 0
    fill(tiny_disk, 4 << 10)
    good = tree(tiny_disk)
    capsys.readouterr()
    assert main(["export", str(scene), "-q", "-o", str(tiny_disk / "o.vtp")]) == 2
    assert "No space left" in capsys.readouterr().err
    # the real process: VTK's own file code once crashed here (SIGSEGV, double free)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "stviz", "export", str(scene), "-q", "-o",
                        str(tiny_disk / "o.vtm")], env=env, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if not ln.startswith("stviz: replayed")]
    assert len(lines) == 1 and "No space left" in lines[0] and "Traceback" not in r.stderr
    assert tree(tiny_disk) == good


def test_a_file_put_into_an_old_version_folder_is_kept(tmp_path, meshes, other_meshes):
    write_vtk(meshes, tmp_path / "x.vtm")
    (old,) = versions(tmp_path / "x.vtm")
    (tmp_path / "x.vtm.d" / old / "notes.txt").write_text("mine")
    write_vtk(other_meshes, tmp_path / "x.vtm")
    assert (tmp_path / "x.vtm.d" / old / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in (tmp_path / "x.vtm.d" / old).iterdir()) == ["notes.txt"]
    assert_same_multiblock(tmp_path / "x.vtm", other_meshes)


def test_a_missing_output_folder_is_one_error(tmp_path, meshes):
    with pytest.raises(StvizError, match=r"nowhere.*cannot write: No such file"):
        write_vtk(meshes, tmp_path / "nowhere" / "x.vtm")
    with pytest.raises(StvizError, match=r"nowhere.*No such file"):
        write_vtk(meshes, tmp_path / "nowhere" / "x.vtp")
    assert sorted(p.name for p in tmp_path.iterdir()) == []
