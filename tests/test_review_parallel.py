"""Issue 22: a review's scenes in worker processes (--jobs) or on a Dask cluster
(--scheduler) give the report and metrics of a serial run; a scene that cannot
run fails alone; a worker that dies does not lose its scene."""
import json
import re

import pytest

from review_farm import (DRAG, NO_SUCH_INDIVIDUAL, cli, make_review, metrics, pictures,
                         without_timings)

pytestmark = pytest.mark.usefixtures("rendering")

SCENES = [("held", "a.csv", ""), ("dragged", "a.csv", DRAG), ("other", "b.csv", "")]


def _report(out):
    page = (out / "report.html").read_text()
    page = re.sub(r"Reviewed in .*?&nbsp;s", "Reviewed in T", page)
    return re.sub(r"<td class=n>[^<]*</td></tr>", "<td class=n>T</td></tr>", page)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    pytest.importorskip("dask.distributed")
    base = tmp_path_factory.mktemp("farm")
    rv = make_review(base / "in", SCENES)
    done = {}
    for label, args in (("serial", ["-j", "1"]), ("jobs2", ["-j", "2"]),
                        ("cluster", ["--scheduler", "local:2"])):
        r = cli("review", str(rv), "-o", str(base / label), *args, cwd=base)
        done[label] = (r, base / label)
    return done


def test_serial_jobs_and_a_local_cluster_give_the_same_report(runs):
    (r1, o1), (r2, o2), (r3, o3) = runs["serial"], runs["jobs2"], runs["cluster"]
    for r in (r1, r2, r3):
        assert r.returncode == 0, r.stderr
        assert "Traceback" not in r.stderr
    m1 = metrics(o1)
    assert sorted(m1["scenes"]) == ["dragged", "held", "other"]
    assert m1["scenes"]["dragged"]["distortion"]["after"] > 0        # a real edit was measured
    assert without_timings(m1) == without_timings(metrics(o2)) == without_timings(metrics(o3))
    pics = pictures(o1)
    assert len(pics) == 3 * 4                          # top, playback, crowd and plot per scene
    assert pics == pictures(o2) == pictures(o3)
    assert _report(o1) == _report(o2) == _report(o3)
    # only the timings differ: the files are otherwise byte for byte the same
    strip = lambda o: json.dumps(without_timings(json.loads((o / "metrics.json").read_text())), indent=2)
    assert strip(o1) == strip(o2) == strip(o3)


def test_a_scene_that_cannot_run_fails_alone(tmp_path, jobs="2"):
    rv = make_review(tmp_path / "in", [("held", "a.csv", ""), ("broken", "a.csv", NO_SUCH_INDIVIDUAL),
                                       ("other", "b.csv", "")])
    r = cli("review", str(rv), "-o", "out", "-j", jobs, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith("stviz: error:")]
    assert len(errors) == 1 and "broken" in errors[0] and "no individual 99" in errors[0], r.stderr
    doc = metrics(tmp_path / "out")
    assert sorted(doc["scenes"]) == ["held", "other"]                 # the others finished
    assert list(doc["errors"]) == ["broken"] and "no individual 99" in doc["errors"]["broken"]
    page = (tmp_path / "out" / "report.html").read_text()
    assert "could not run" in page and "no individual 99" in page
    assert not (tmp_path / "out" / "broken").exists() or \
        not list((tmp_path / "out" / "broken").glob("*.png"))       # nothing drawn for it


def test_a_worker_killed_during_a_scene_does_not_lose_it(tmp_path):
    pytest.importorskip("dask.distributed")
    import cloudpickle
    import review_farm
    from stviz.review import parallel
    from stviz.review.run import load_review
    cloudpickle.register_pickle_by_value(review_farm)
    rv = load_review(make_review(tmp_path / "in", [("held", "a.csv", "")]))
    e = rv["entries"][0]
    marker = tmp_path / "died"
    got = {}
    job = (0, (str(marker), e, rv["size"], rv["playback"], rv["frames"], "held"))
    parallel.run_cluster([job], review_farm.dying_scene_job,
                         lambda k, result, error: got.setdefault(k, (result, error)), "local:2")
    result, error = got[0]
    assert error is None
    (row, files), pid = result
    assert marker.exists() and int(marker.read_text()) != pid    # a first worker died in it
    assert row["name"] == "held" and row["metrics"]["individuals"] == 5
    assert {"top.png", "plot.png", "crowd.png", "playback.webp"} <= set(files)


@pytest.mark.parametrize("address", ["local:0", "local:x", "local:-3", "local:999"])
def test_a_bad_local_cluster_size_is_one_line(tmp_path, capsys, address):
    pytest.importorskip("dask.distributed")
    from stviz.cli import main
    rv = make_review(tmp_path / "in", [("held", "a.csv", "")])
    assert main(["review", str(rv), "-o", str(tmp_path / "out"), "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "local:N" in err, err
    assert not (tmp_path / "out" / "metrics.json").exists()


@pytest.mark.parametrize("jobs", ["0", "-1", "two", "100000"])
def test_bad_jobs_are_refused(tmp_path, capsys, jobs):
    from stviz.cli import main
    rv = make_review(tmp_path / "in", [("held", "a.csv", "")])
    assert main(["review", str(rv), "-o", str(tmp_path / "out"), "-j", jobs]) == 2
    err = capsys.readouterr().err
    assert "--jobs" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_cluster_worker_that_sees_other_files_refuses_the_scene(tmp_path):
    """On a cluster the workers read the scene's files at the review's paths; a
    worker whose copy differs (or is missing) names the file instead of drawing
    something else."""
    from solver.errors import StvizError
    from stviz.review import cache
    from stviz.review.run import load_review, scene_job
    rv = load_review(make_review(tmp_path / "in", [("held", "a.csv", "")]))
    e = rv["entries"][0]
    src = tmp_path / "in" / "a.csv"
    args = (e, rv["size"], rv["playback"], rv["frames"], "held", None)
    with pytest.raises(StvizError, match="sees a different .*a.csv.*shared file system"):
        scene_job(*args, {str(e["file"]): cache.file_sha(e["file"]), str(src): "0" * 64})
    with pytest.raises(StvizError, match="does not see .*gone.csv"):
        scene_job(*args, {str(tmp_path / "gone.csv"): "0" * 64})
