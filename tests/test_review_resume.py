"""Issue 22: a review run again reruns only the scenes whose inputs changed; a
killed or interrupted review, run again, finishes only what is missing."""
import os
import signal
import time

import pytest

from review_farm import (DRAG, cli, make_review, metrics, popen, stamps, without_timings)
from solver.dev.synth import marching_group
from solver.io import write_csv

pytestmark = pytest.mark.usefixtures("rendering")

SCENES = [("held", "a.csv", ""), ("dragged", "a.csv", DRAG), ("other", "b.csv", "")]
RECORD = "review-scene.json"


def _reused(out):
    return sorted(k for k, t in metrics(out)["timings"].items() if t["reused"])


def _folder_stamps(out, folder):
    return {k: v for k, v in stamps(out).items() if k.startswith(folder + "/")}


def _wait_for(paths, proc, most=240):
    t = time.monotonic()
    while not any(p.exists() for p in paths):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t < most, "no scene finished"
        time.sleep(0.05)


def test_changing_one_source_reruns_only_the_scenes_that_use_it(tmp_path):
    rv = make_review(tmp_path / "in", SCENES)
    out = tmp_path / "out"
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    first = metrics(out)
    assert _reused(out) == []
    before = stamps(out)
    # the same bytes, a new modification time: nothing reruns, nothing is rewritten
    os.utime(rv.parent / "a.csv", ns=(1, 1))
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _reused(out) == ["dragged", "held", "other"] and "3 reused" in r.stdout
    assert without_timings(metrics(out)) == without_timings(first)
    assert {k: v for k, v in stamps(out).items() if "/" in k} == \
        {k: v for k, v in before.items() if "/" in k}
    assert "reused from an earlier run" in (out / "report.html").read_text()
    # b.csv changes: only the scene reading it runs again
    write_csv(marching_group(5, 41, fps=10, spacing=1.4, columns=5, jitter=0.05, seed=9),
              rv.parent / "b.csv")
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _reused(out) == ["dragged", "held"]
    after = stamps(out)
    assert _folder_stamps(out, "held") == {k: v for k, v in before.items() if k.startswith("held/")}
    assert all(after[k] != before[k] for k in before if k.startswith("other/"))
    assert metrics(out)["scenes"]["other"] != first["scenes"]["other"]          # really re-measured
    # a picture deleted: its scene runs again; --force runs all
    (out / "held" / "plot.png").unlink()
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0 and _reused(out) == ["dragged", "other"] and (out / "held" / "plot.png").exists()
    r = cli("review", str(rv), "-o", str(out), "-j", "1", "--force", cwd=tmp_path)
    assert r.returncode == 0 and _reused(out) == []


def test_a_changed_scene_file_or_review_override_reruns_that_scene(tmp_path):
    rv = make_review(tmp_path / "in", SCENES[:2])
    out = tmp_path / "out"
    assert cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path).returncode == 0
    s1 = rv.parent / "s1.toml"
    s1.write_text(s1.read_text().replace("by = [0.0, 0.6]", "by = [0.0, 0.5]"))
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _reused(out) == ["held"]
    rv.write_text(rv.read_text().replace('file = "s0.toml"', 'file = "s0.toml"\nsolver = { beta = 0.5 }'))
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _reused(out) == ["dragged"]


def test_a_killed_review_run_again_finishes_only_what_is_missing(tmp_path):
    rv = make_review(tmp_path / "in", SCENES)
    out = tmp_path / "out"
    p = popen("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    _wait_for([out / f / RECORD for f in ("held", "dragged", "other")], p)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait(30)
    finished = sorted(f for f in ("held", "dragged", "other") if (out / f / RECORD).exists())
    assert 1 <= len(finished) < 3
    assert not (out / "metrics.json").exists() and not (out / "report.html").exists()
    kept = {f: _folder_stamps(out, f) for f in finished}
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _reused(out) == finished
    assert {f: _folder_stamps(out, f) for f in finished} == kept         # not run again
    assert sorted(metrics(out)["scenes"]) == ["dragged", "held", "other"]


def test_ctrl_c_stops_the_workers_and_leaves_only_whole_scenes(tmp_path):
    psutil = pytest.importorskip("psutil")
    rv = make_review(tmp_path / "in", SCENES + [("held again", "a.csv", ""), ("other again", "b.csv", "")])
    out = tmp_path / "out"
    p = popen("review", str(rv), "-o", str(out), "-j", "2", cwd=tmp_path)
    folders = ["held", "dragged", "other", "held-again", "other-again"]
    _wait_for([out / f / RECORD for f in folders], p)
    workers = psutil.Process(p.pid).children(recursive=True)
    assert workers
    os.kill(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive, alive
    assert not (out / "metrics.json").exists() and not (out / "report.html").exists()
    leftovers = [q for q in out.rglob("*") if q.is_file() and q.name not in
                 ("top.png", "plot.png", "crowd.png", "playback.webp", RECORD)]
    assert not leftovers, leftovers
    finished = sorted(f for f in folders if (out / f / RECORD).exists())
    for f in folders:                             # a scene's pictures only with its record
        if f not in finished and (out / f).exists():
            assert not list((out / f).iterdir()), f
    r = cli("review", str(rv), "-o", str(out), "-j", "2", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert len(_reused(out)) == len(finished) and len(metrics(out)["scenes"]) == 5


def test_a_damaged_record_reruns_its_scene_and_a_fifo_in_its_place_is_refused(tmp_path):
    rv = make_review(tmp_path / "in", SCENES[:1])
    out = tmp_path / "out"
    assert cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path).returncode == 0
    good = metrics(out)
    (out / "held" / RECORD).write_text('{"layout": 1, "key": ')          # cut short
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _reused(out) == [] and without_timings(metrics(out)) == without_timings(good)
    (out / "held" / RECORD).unlink()
    os.mkfifo(out / "held" / RECORD)                  # read it and the review would hang
    r = cli("review", str(rv), "-o", str(out), "-j", "1", cwd=tmp_path, timeout=300)
    assert r.returncode == 2 and RECORD in r.stderr and r.stderr.count("\n") == 1, r.stderr
