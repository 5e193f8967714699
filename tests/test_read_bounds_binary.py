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
        (h5(d / "repeated.h5", repeated), [], ["duplicate rows for agent 1 at frame 0"]),
        (h5(d / "far.h5", far_frames), [], ["far.h5", "beyond +-1e+15"]),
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
