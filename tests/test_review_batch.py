"""stviz.review.batch: `stviz apply` / `stviz export` of several scenes or a
review file into one folder.  Measured: the outputs are byte for byte the
single commands' (also with -j 2 worker processes); a bad scene fails alone
with its one line and exit 2 while the others are written; outputs that would
collide, or land on an input of any scene, refuse the batch before anything is
written; a review file's entries are named after them and keep their
overrides; Ctrl-C leaves only whole outputs and no private folder."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from conftest import SCENES
from stviz.cli import main
from stviz.review import batch

UNRESOLVED = """
[scene]
name = "stuck"
threshold = 0.5

[[clips]]
name = "a"
source = "fig3.csv.gz"
fps = 30

[[post]]
op = "collisions"
threshold = 5.0
max_iterations = 0
"""


@pytest.fixture
def scenes(tmp_path):
    """fig3, fig5 and a renamed copy of fig3 (three stems) beside their motions."""
    d = tmp_path / "scenes"
    (d / "motions").mkdir(parents=True)
    for m in ("fig3.csv.gz", "fig5.csv.gz"):
        shutil.copy(SCENES / "motions" / m, d / "motions" / m)
    for s in ("fig3.toml", "fig5.toml"):
        shutil.copy(SCENES / s, d / s)
    shutil.copy(SCENES / "fig3.toml", d / "rows.toml")
    return d


def _tree(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _single(scene, out, *extra):
    assert main(["apply", str(scene), "-o", str(out), *extra]) == 0
    return out.read_bytes()


def test_batch_apply_with_two_workers_equals_three_single_applies_byte_for_byte(scenes, tmp_path, capsys):
    out = tmp_path / "out"
    names = ["fig3.toml", "fig5.toml", "rows.toml"]
    assert main(["apply", *[str(scenes / n) for n in names], "-o", str(out), "-j", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert sorted(lines) == sorted(l for l in lines if l.startswith(f"wrote {out}/"))
    assert len(lines) == 3
    assert sorted(_tree(out)) == ["fig3.csv", "fig5.csv", "rows.csv"]     # nothing else left
    for n in names:
        stem = Path(n).stem
        assert (out / f"{stem}.csv").read_bytes() == _single(scenes / n, tmp_path / f"one-{stem}.csv")


def test_batch_export_in_this_process_writes_the_single_exports_bytes(scenes, tmp_path):
    out = tmp_path / "out"
    assert main(["export", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), "-o", str(out),
                 "--suffix", "usda", "-j", "1"]) == 0
    for stem in ("fig3", "fig5"):
        one = tmp_path / f"{stem}.usda"
        assert main(["export", str(scenes / f"{stem}.toml"), "-o", str(one)]) == 0
        assert (out / f"{stem}.usda").read_bytes() == one.read_bytes()


def test_a_bad_scene_fails_alone_with_its_line_and_exit_2(scenes, tmp_path, capsys):
    (scenes / "missing.toml").write_text('[scene]\nname = "m"\n[[clips]]\nsource = "nope.csv"\nfps = 30\n')
    shutil.copy(scenes / "motions" / "fig3.csv.gz", scenes / "fig3.csv.gz")
    (scenes / "stuck.toml").write_text(UNRESOLVED)                  # fails at run time, in its job
    out = tmp_path / "out"
    rc = main(["apply", str(scenes / "fig3.toml"), str(scenes / "missing.toml"), str(scenes / "stuck.toml"),
               str(scenes / "fig5.toml"), "-o", str(out), "-j", "1"])
    cap = capsys.readouterr()
    assert rc == 2
    assert sorted(_tree(out)) == ["fig3.csv", "fig5.csv"]
    errs = [l for l in cap.err.splitlines() if l.startswith("stviz: error:")]
    assert len(errs) == 2
    assert "missing.toml" in errs[0] and "nope.csv" in errs[0]
    assert "stuck.toml" in errs[1]
    assert "2 of 4 scenes could not be written; 2 written" in cap.err
    assert "Traceback" not in cap.err


def test_a_bad_scene_in_worker_processes_fails_alone(scenes, tmp_path, capsys):
    shutil.copy(scenes / "motions" / "fig3.csv.gz", scenes / "fig3.csv.gz")
    (scenes / "stuck.toml").write_text(UNRESOLVED)
    out = tmp_path / "out"
    rc = main(["apply", str(scenes / "stuck.toml"), str(scenes / "fig3.toml"), "-o", str(out), "-j", "2"])
    assert rc == 2
    assert sorted(_tree(out)) == ["fig3.csv"]
    assert sum(l.startswith("stviz: error: scene") for l in capsys.readouterr().err.splitlines()) == 1


def test_outputs_that_would_collide_are_refused_before_anything_runs(scenes, tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(scenes / "fig3.toml", other / "FIG3.toml")          # the same name, case aside
    out = tmp_path / "out"
    rc = main(["apply", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), str(other / "FIG3.toml"),
               "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "would both be written to" in err[0]
    assert not out.exists()                                         # nothing made, nothing ran


def test_an_output_over_any_scenes_input_refuses_the_whole_batch(scenes, tmp_path, capsys):
    data = tmp_path / "data"
    data.mkdir()
    from solver.io import read_motion, write_csv
    m = read_motion(scenes / "motions" / "fig3.csv.gz", fps=30)
    write_csv(m, data / "a.csv")
    write_csv(m, data / "b.csv")
    before = _tree(data)
    rc = main(["apply", str(data / "a.csv"), str(data / "b.csv"), "-o", str(data), "--fps", "30"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "refusing to write over a file this command read" in err[0]
    assert _tree(data) == before and not list(data.glob(".stviz-batch-*"))


def test_a_review_file_as_the_input_names_outputs_after_its_entries_and_keeps_overrides(scenes, tmp_path):
    review = scenes / "r.toml"
    review.write_text('[review]\nname = "r"\n\n[[scenes]]\nfile = "fig3.toml"\n\n[[scenes]]\n'
                      'file = "fig3.toml"\nname = "Fig. 3 without scale compensation"\n'
                      'solver = { scale_compensation = false }\n')
    out = tmp_path / "out"
    assert main(["apply", str(review), "-o", str(out), "-j", "1"]) == 0
    assert sorted(_tree(out)) == ["Fig--3-without-scale-compensation.csv", "fig3.csv"]
    plain = _single(scenes / "fig3.toml", tmp_path / "plain.csv")
    assert (out / "fig3.csv").read_bytes() == plain
    assert (out / "Fig--3-without-scale-compensation.csv").read_bytes() != plain   # the override ran


def test_ctrl_c_leaves_only_whole_outputs_and_no_private_folder(scenes, tmp_path, monkeypatch, capsys):
    from stviz.review import parallel
    real = parallel.run_serial

    def interrupted(jobs, call, done):
        real(jobs[:1], call, done)                                  # the first scene finishes
        raise KeyboardInterrupt

    monkeypatch.setattr(parallel, "run_serial", interrupted)
    out = tmp_path / "out"
    rc = main(["apply", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), "-o", str(out), "-j", "1"])
    assert rc == 130
    assert sorted(p.name for p in out.iterdir()) == ["fig3.csv"]
    assert (out / "fig3.csv").read_bytes() == _single(scenes / "fig3.toml", tmp_path / "one.csv")
    assert "interrupted: 1 of 2 scenes written" in capsys.readouterr().err


def test_the_batch_options_and_formats_are_checked_before_anything_runs(scenes, tmp_path, capsys):
    one = tmp_path / "one.csv"
    assert main(["apply", str(scenes / "fig3.toml"), "-o", str(one), "--suffix", ".csv"]) == 2
    assert "--suffix is for several scenes" in capsys.readouterr().err
    out = tmp_path / "out"
    assert main(["export", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), "-o", str(out),
                 "--suffix", ".pvd"]) == 2
    assert "one scene at a time" in capsys.readouterr().err
    assert main(["apply", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), "-o", str(out),
                 "--suffix", ".png"]) == 2
    assert "unknown output format" in capsys.readouterr().err
    (tmp_path / "afile").write_text("x")
    assert main(["apply", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), "-o",
                 str(tmp_path / "afile")]) == 2
    assert "names a folder" in capsys.readouterr().err
    assert not out.exists()


def test_a_review_file_is_told_from_a_scene_file(scenes, tmp_path):
    assert batch.is_review_file(SCENES / "review.toml")
    assert not batch.is_review_file(scenes / "fig3.toml")
    assert not batch.is_review_file(tmp_path / "missing.toml")


def test_batch_apply_on_a_local_cluster_writes_the_single_applies_bytes(scenes, tmp_path):
    pytest.importorskip("dask.distributed")
    out = tmp_path / "out"
    assert main(["apply", str(scenes / "fig3.toml"), str(scenes / "fig5.toml"), "-o", str(out),
                 "--scheduler", "local:2"]) == 0
    assert sorted(_tree(out)) == ["fig3.csv", "fig5.csv"]
    for stem in ("fig3", "fig5"):
        assert (out / f"{stem}.csv").read_bytes() == _single(scenes / f"{stem}.toml", tmp_path / f"{stem}.csv")
